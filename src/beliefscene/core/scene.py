"""Torch-free data model of a (Belief) Scene Graph: building -> rooms -> objects and blind nodes.

Coordinates are metres, z up. Descendant edges are implicit in the nesting (a room's objects and
blind nodes lie inside it); room-room adjacency edges are explicit in ``SceneGraph.edges``.
All types are frozen: transforms return new objects (``dataclasses.replace``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from beliefscene.core.labels import map_label

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Bounds:
    """Axis-aligned box, ``min``/``max`` corners in metres."""

    min: Vec3
    max: Vec3

    @property
    def size(self) -> Vec3:
        return (self.max[0] - self.min[0], self.max[1] - self.min[1], self.max[2] - self.min[2])

    @property
    def area(self) -> float:
        """Floor area of the XY box in square metres."""
        return self.size[0] * self.size[1]

    def contains_xy(self, x: float, y: float, tolerance: float = 0.0) -> bool:
        return (
            self.min[0] - tolerance <= x <= self.max[0] + tolerance
            and self.min[1] - tolerance <= y <= self.max[1] + tolerance
        )


@dataclass(frozen=True)
class ObjectNode:
    """An observed object. ``label`` is a class name when it maps, else the raw label (unknown).

    ``size`` is the full extent (dx, dy, dz) in the object's frame, rotated by ``yaw`` (radians,
    about z); None means a small object whose footprint is the cell of its position.
    ``class_similarity`` is set when ``label`` was mapped from ``raw_label`` by meaning
    (``beliefscene.ontology.vocabulary``; ``label`` is then a class or ``"other"``).
    """

    id: str
    label: str
    position: Vec3
    size: Vec3 | None = None
    yaw: float = 0.0
    raw_label: str | None = None
    class_similarity: float | None = None

    @cached_property
    def class_name(self) -> str | None:
        """The class of ``label`` (``core.labels.map_label``): None when unknown or ignored. Resolved once per
        node (kept in the instance ``__dict__``, outside the fields: equality, hashing, ``replace`` and
        ``asdict`` see the fields only)."""
        return map_label(self.label)


@dataclass(frozen=True)
class Candidate:
    """One entry of a blind node's ranked search list: a cell centre (metres), its cell and the
    probability the model's search distribution gives that cell."""

    position: Vec3
    cell: tuple[int, int]
    probability: float


@dataclass(frozen=True)
class BlindNode:
    """An expected but unobserved object of a room.

    Input blind nodes have a ``count``; after composition each placed instance is one BlindNode
    with ``count == 1``, a ``position`` (metres), the heatmap ``cell`` (row, col) it came from and
    its ``candidates``: the top-k cells of the search list, best first, and the box it was placed as:
    ``size`` (dx, dy, dz, metres, in its frame) and ``yaw`` (radians about z). ``raw_label`` and
    ``class_similarity`` are set when ``label`` was mapped by meaning (as for ``ObjectNode``).
    """

    label: str
    count: int = 1
    probability: float | None = None
    position: Vec3 | None = None
    cell: tuple[int, int] | None = None
    candidates: tuple[Candidate, ...] = ()
    raw_label: str | None = None
    class_similarity: float | None = None
    size: Vec3 | None = None
    yaw: float = 0.0

    @cached_property
    def class_name(self) -> str | None:
        """The class of ``label`` (``core.labels.map_label``): None when unknown or ignored. Resolved once per
        node (kept in the instance ``__dict__``, outside the fields: equality, hashing, ``replace`` and
        ``asdict`` see the fields only)."""
        return map_label(self.label)


@dataclass(frozen=True)
class Room:
    """A room with its axis-aligned bounds and its objects; ``type`` is metadata, not model input."""

    id: str
    bounds: Bounds
    type: str | None = None
    level: int = 0
    objects: tuple[ObjectNode, ...] = ()
    blind: tuple[BlindNode, ...] = ()
    polygon: tuple[tuple[float, float], ...] | None = None


@dataclass(frozen=True)
class SceneGraph:
    """One building: its rooms and the room-room adjacency edges (pairs of room ids)."""

    id: str
    rooms: tuple[Room, ...]
    source: str = "unknown"
    edges: tuple[tuple[str, str], ...] = ()
    meta: dict[str, object] = field(default_factory=dict, compare=False)

    def room(self, room_id: str) -> Room:
        for room in self.rooms:
            if room.id == room_id:
                return room
        raise KeyError(room_id)

    @property
    def num_objects(self) -> int:
        return sum(len(room.objects) for room in self.rooms)
