"""The portals of a building: the types (``Portal``, ``Connectivity``) and the portals read from the scene itself.

A procedural building's edges become its door objects on the rooms' shared wall, else open passages mid-wall
(``procedural_portals``); a Spark-DSG scene's room edges become passages (``edge_portals``); a scene with
neither gets a door mid-wall for every pair of touching room boxes (``touching_boxes``, one warning). Rooms of
two levels are joined by stairs of ``STAIRS_M_PER_RISE`` metres per metre climbed.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.scene import Bounds, Room, SceneGraph, Vec3
from beliefscene.io.common import adjacency_edges

__all__ = [
    "STAIRS_M_PER_RISE",
    "STAIRS_RISE_M",
    "Connectivity",
    "Portal",
    "box_portal",
    "edge_portals",
    "on_floor",
    "procedural_portals",
    "shared_point",
    "touching_boxes",
]

STAIRS_M_PER_RISE = 1.7
"""Walking metres per metre climbed, for stairs of unknown length (Gibson's: 4.2-4.6 m for 2.6-2.7 m floors)."""
STAIRS_RISE_M = 1.0
"""A Matterport passage climbing more than this is a staircase."""
DOOR_OBJECT_WALL_M = 0.1
"""A procedural door object this close to two rooms' shared wall is their door."""

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Portal:
    """A way from one room to another: ``ends[i]`` is the point (metres) on the side of ``rooms[i]``;
    ``cost`` the metres to go from one end to the other (0 for a door, the stairs' length for stairs);
    ``source`` what says it is there: a connectivity source (``Connectivity.source``), a joining rule
    (``JOIN_RULES``), or "given" (made by hand)."""

    rooms: tuple[str, str]
    ends: tuple[Vec3, Vec3]
    kind: str  # "door" | "stairs" | "passage" | "touching"
    cost: float = 0.0
    source: str = "given"


@dataclass(frozen=True)
class Connectivity:
    """The portals of a building, where they come from, and whether they are guessed from touching boxes.
    ``rules``: the joining rules (``JOIN_RULES``) that added portals after the source's own; ``viewpoints``:
    (room id, position in metres) of a navigation graph's included viewpoints, for ``join_components``."""

    portals: tuple[Portal, ...]
    source: str  # "gibson-map" | "mp3d-navigation" | "dsg" | "procedural" | "touching-boxes"
    fallback: bool  # True when guessed from touching room boxes (walls become doors)
    rules: tuple[str, ...] = ()
    viewpoints: tuple[tuple[str, Vec3], ...] = ()


def on_floor(position: Array, room: Room) -> Vec3:
    """``position`` [3] brought down to the floor of ``room``."""
    return (float(position[0]), float(position[1]), room.bounds.min[2])


# --- from the scene itself -------------------------------------------------------------------------------------


def shared_point(a: Bounds, b: Bounds) -> tuple[float, float]:
    """XY middle (metres) of where two boxes meet: on each axis the middle of their overlap (or of their gap)."""
    return (
        (max(a.min[0], b.min[0]) + min(a.max[0], b.max[0])) / 2,
        (max(a.min[1], b.min[1]) + min(a.max[1], b.max[1])) / 2,
    )


def box_portal(a: Room, b: Room, kind: str, xy: tuple[float, float] | None = None, source: str = "given") -> Portal:
    """A portal at ``xy`` (default: ``shared_point`` of the boxes), each end on its room's floor; rooms of two
    levels are joined by stairs of ``STAIRS_M_PER_RISE`` metres per metre between their floors."""
    x, y = xy if xy is not None else shared_point(a.bounds, b.bounds)
    za, zb = a.bounds.min[2], b.bounds.min[2]
    ends = ((x, y, za), (x, y, zb))
    if a.level != b.level:
        return Portal((a.id, b.id), ends, "stairs", STAIRS_M_PER_RISE * abs(zb - za), source)
    return Portal((a.id, b.id), ends, kind, source=source)


def edge_portals(scene: SceneGraph, edges: Iterable[tuple[str, str]], kind: str, source: str) -> tuple[Portal, ...]:
    rooms = {room.id: room for room in scene.rooms}
    pairs = [(a, b) for a, b in edges if a in rooms and b in rooms and a != b]
    return tuple(box_portal(rooms[a], rooms[b], kind, source=source) for a, b in pairs)


def touching_boxes(scene: SceneGraph) -> Connectivity:
    """Every pair of touching room boxes (the scene's edges, else computed) joined by a door mid-wall; warns once."""
    edges = scene.edges or adjacency_edges(scene.rooms)
    guess = f"{len(edges)} doors guessed from touching room boxes (every shared wall becomes a door)"
    warnings.warn(f"scene {scene.id}: no connectivity file and no known doors; {guess}", BeliefSceneWarning, 3)
    return Connectivity(edge_portals(scene, edges, "touching", "touching-boxes"), "touching-boxes", fallback=True)


def _door_on_wall(a: Room, b: Room) -> tuple[float, float] | None:
    """XY of a door object of ``a`` or ``b`` standing on their shared wall; None when none does."""
    lo = np.maximum(a.bounds.min[:2], b.bounds.min[:2])
    hi = np.minimum(a.bounds.max[:2], b.bounds.max[:2])
    across = int(np.argmin(hi - lo))  # the wall is the line where the boxes meet on this axis
    along, line = 1 - across, float(lo[across] + hi[across]) / 2
    for obj in (*a.objects, *b.objects):
        p = obj.position
        if obj.label == "door" and abs(p[across] - line) <= DOOR_OBJECT_WALL_M and lo[along] < p[along] < hi[along]:
            return (line, p[1]) if across == 0 else (p[0], line)
    return None


def procedural_portals(scene: SceneGraph) -> tuple[Portal, ...]:
    """Portals of a procedural building's edges: the door object on the rooms' shared wall ("door"), else an
    open passage mid-wall ("passage"); an edge between levels is the stairs between the two hallways."""
    rooms = {room.id: room for room in scene.rooms}
    portals = []
    for a_id, b_id in scene.edges:
        if a_id not in rooms or b_id not in rooms:
            continue
        a, b = rooms[a_id], rooms[b_id]
        door = _door_on_wall(a, b) if a.level == b.level else None
        if door is None:
            portals.append(box_portal(a, b, "passage", source="procedural"))
        else:
            portals.append(box_portal(a, b, "door", door, "procedural"))
    return tuple(portals)
