"""The spatial ontology Omega: a room-type x class matrix in [0, 1], its file format and a data reference.

``matrix[i, j]`` says how strongly class ``classes[j]`` is expected in a room of type ``rooms[i]``
(the paper's biadjacency matrix Omega, ``[rooms, classes]``). Files follow ``beliefscene.ontology/1``
(``docs/design.md`` sections 3 and 8).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.files import atomic_write_text, one_line, read_json
from beliefscene.core.labels import CLASSES, ROOM_TYPES

if TYPE_CHECKING:
    from beliefscene.core.scene import SceneGraph

FORMAT = "beliefscene.ontology/1"

NEUTRAL = 0.5
"""Value of a class the ontology does not know: neither expected nor unexpected."""

MIN_SHARED = 0.5
"""Least share of the model's classes in an ontology file, and of its rooms among the known room
types, below which ``load_ontology`` warns (the classes missing count as ``NEUTRAL``)."""

ROOMS: tuple[str, ...] = (
    "bathroom", "toilet", "bedroom", "closet", "kitchen", "dining_room", "living_room", "family_room",
    "tv_room", "lounge", "rec_room", "office", "library", "meeting_room", "classroom", "gym",
    "entryway", "hallway", "laundry_room", "utility_room", "garage", "porch", "balcony",
)  # fmt: skip
"""Room types of the default ontology: the rooms of ``labels.ROOM_TYPES`` a building has as rooms
(not stairs, outdoor areas, bars, booths, spas or 'other')."""

_ROOM_WORDS: dict[str, str] = {"toilet": "half bathroom", "tv_room": "TV room", "rec_room": "recreation room"}
_CLASS_WORDS: dict[str, str] = {"tv": "TV", "plant": "potted plant", "picture": "framed picture"}


def room_words(room: str) -> str:
    """A room type in natural words for a language model ("dining_room" -> "dining room")."""
    return _ROOM_WORDS.get(room, room.replace("_", " "))


def class_words(name: str) -> str:
    """A class name in natural words ("chest_of_drawers" -> "chest of drawers", "tv" -> "TV")."""
    return _CLASS_WORDS.get(name, name.replace("_", " "))


def with_article(words: str) -> str:
    """``words`` with its indefinite article ("an oven", "a TV")."""
    return ("an " if words[:1].lower() in "aeiou" else "a ") + words


@dataclass(frozen=True)
class Ontology:
    """Omega: ``matrix`` is ``[rooms, classes]`` in [0, 1]; ``provenance`` says how it was made."""

    rooms: tuple[str, ...]
    classes: tuple[str, ...]
    matrix: np.ndarray
    provenance: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        matrix = np.asarray(self.matrix, dtype=np.float64)
        if matrix.shape != (len(self.rooms), len(self.classes)):
            expected = (len(self.rooms), len(self.classes))
            raise ValueError(f"matrix shape {matrix.shape} != (rooms, classes) = {expected}")
        if not np.all(np.isfinite(matrix)) or matrix.min(initial=0.0) < 0.0 or matrix.max(initial=0.0) > 1.0:
            raise ValueError("matrix values must be finite and in [0, 1]")
        matrix.setflags(write=False)
        object.__setattr__(self, "matrix", matrix)
        object.__setattr__(self, "rooms", tuple(self.rooms))
        object.__setattr__(self, "classes", tuple(self.classes))

    def aligned(self, classes: Sequence[str] = CLASSES, fill: float = NEUTRAL) -> np.ndarray:
        """The matrix ``[rooms, len(classes)]`` with columns in the order of ``classes``; unknown ones get ``fill``."""
        index = {name: j for j, name in enumerate(self.classes)}
        out = np.full((len(self.rooms), len(classes)), fill, dtype=np.float64)
        for k, name in enumerate(classes):
            if name in index:
                out[:, k] = self.matrix[:, index[name]]
        return out

    def row(self, room: str) -> np.ndarray:
        """The ``[classes]`` row of one room type (KeyError if the ontology has no such room)."""
        if room not in self.rooms:
            raise KeyError(room)
        return np.asarray(self.matrix[self.rooms.index(room)])

    def value(self, room: str, name: str) -> float:
        """Omega of one (room type, class) pair."""
        return float(self.row(room)[self.classes.index(name)])


def ontology_to_json(ontology: Ontology) -> dict[str, Any]:
    """The ``beliefscene.ontology/1`` JSON object of an ontology (values rounded to 4 decimals)."""
    return {
        "format": FORMAT,
        "rooms": list(ontology.rooms),
        "classes": list(ontology.classes),
        "matrix": [[round(float(v), 4) for v in row] for row in ontology.matrix],
        "provenance": ontology.provenance,
    }


def save_ontology(ontology: Ontology, path: str | Path) -> Path:
    """Write an ontology file atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(ontology_to_json(ontology), indent=1) + "\n")
    return path


def _names(data: dict[str, Any], key: str, path: Path) -> tuple[str, ...]:
    names = data.get(key)
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise BeliefSceneError(f"'{key}' must be a non-empty list of names", path)
    if len(set(names)) != len(names):
        raise BeliefSceneError(f"'{key}' has duplicate names", path)
    return tuple(names)


def _matrix(data: dict[str, Any], shape: tuple[int, int], path: Path) -> np.ndarray:
    rows = data.get("matrix")
    if not isinstance(rows, list) or len(rows) != shape[0]:
        raise BeliefSceneError(f"'matrix' must be a list of {shape[0]} rows (one per room)", path)
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != shape[1]:
            raise BeliefSceneError(f"'matrix' row {i} must have {shape[1]} values (one per class)", path)
        for j, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0 <= v <= 1:  # NaN fails too
                value = one_line(repr(v), 40)
                raise BeliefSceneError(f"'matrix'[{i}][{j}] = {value} is not a number in [0, 1]", path)
    return np.array(rows, dtype=np.float64)


def ontology_from_json(data: Any, path: str | Path = "<ontology>") -> Ontology:
    """Validate a ``beliefscene.ontology/1`` object; one clear BeliefSceneError naming ``path`` if it is bad."""
    path = Path(path)
    if not isinstance(data, dict):
        raise BeliefSceneError("an ontology file must hold a JSON object", path)
    if data.get("format") != FORMAT:
        raise BeliefSceneError(f"'format' must be {FORMAT!r}, got {data.get('format')!r}", path)
    rooms = _names(data, "rooms", path)
    classes = _names(data, "classes", path)
    matrix = _matrix(data, (len(rooms), len(classes)), path)
    provenance = data.get("provenance", {})
    if not isinstance(provenance, dict):
        raise BeliefSceneError("'provenance' must be a JSON object", path)
    return Ontology(rooms, classes, matrix, provenance)


def _listed(names: Sequence[str]) -> str:
    return ", ".join(names[:5]) + (", ..." if len(names) > 5 else "")


def mismatch_problems(ontology: Ontology) -> list[str]:
    """What an ontology shares too little of (``MIN_SHARED``) with the model: the model's classes
    (``labels.CLASSES``; the missing ones count as ``NEUTRAL``) and the known room types
    (``labels.ROOM_TYPES``; a scene's rooms never match the others)."""
    problems = []
    shared = [name for name in CLASSES if name in ontology.classes]
    if len(shared) < MIN_SHARED * len(CLASSES):
        foreign = [name for name in ontology.classes if name not in CLASSES]
        named = f" (not model classes: {_listed(foreign)})" if foreign else ""
        problems.append(f"only {len(shared)} of the model's {len(CLASSES)} classes are in the ontology{named}; "
                        f"the other {len(CLASSES) - len(shared)} count as {NEUTRAL} (neutral)")  # fmt: skip
    unknown = [room for room in ontology.rooms if room not in ROOM_TYPES]
    if len(ontology.rooms) - len(unknown) < MIN_SHARED * len(ontology.rooms):
        problems.append(f"{len(unknown)} of its {len(ontology.rooms)} room types are not room types beliefscene "
                        f"knows ({_listed(unknown)}); rooms of a scene never match them")  # fmt: skip
    return problems


def load_ontology(path: str | Path) -> Ontology:
    """Read and validate an ontology file (the project's safe JSON reader: depth and number size bounded);
    one warning when it shares too little with the model (``mismatch_problems``)."""
    path = Path(path)
    if not path.exists():
        raise BeliefSceneError("no such ontology file", path)
    ontology = ontology_from_json(read_json(path, "ontology"), path)
    for problem in mismatch_problems(ontology):
        warnings.warn(f"{path}: {problem}", BeliefSceneWarning, stacklevel=2)
    return ontology


def default_ontology() -> Ontology:
    """The shipped ontology (``resources/ontology.json``; its provenance says how it was built)."""
    resource = resources.files("beliefscene").joinpath("resources/ontology.json")
    return ontology_from_json(json.loads(resource.read_text("utf-8")), "beliefscene/resources/ontology.json")


def scene_room_counts(scene: SceneGraph) -> tuple[list[str | None], np.ndarray]:
    """Room types and ``[rooms, classes]`` object counts of one building (the input of
    ``cooccurrence_ontology``; labels that map to no class are ignored)."""
    from beliefscene.core.labels import CLASS_INDEX

    counts = np.zeros((len(scene.rooms), len(CLASSES)))
    for k, room in enumerate(scene.rooms):
        for obj in room.objects:
            name = obj.class_name
            if name is not None:
                counts[k, CLASS_INDEX[name]] += 1
    return [room.type for room in scene.rooms], counts


def cooccurrence_ontology(
    room_types: Sequence[str | None],
    counts: np.ndarray,
    classes: Sequence[str] = CLASSES,
    rooms: Sequence[str] | None = None,
) -> Ontology:
    """A data-driven reference: for each room type, the share of its rooms that contain each class.

    ``counts`` is ``[rooms, classes]`` (objects of class j in room k, of type ``room_types[k]``).
    Rooms without a type or without any counted object say nothing and are left out; ``rooms``
    restricts and orders the room types (default: those seen, in order of first appearance).
    """
    counts = np.asarray(counts, dtype=np.float64)
    if counts.shape != (len(room_types), len(classes)):
        raise ValueError(f"counts shape {counts.shape} != (len(room_types), len(classes))")
    observed = [k for k, t in enumerate(room_types) if t is not None and counts[k].sum() > 0]
    seen = list(dict.fromkeys(room_types[k] for k in observed))
    order = [r for r in (rooms if rooms is not None else seen) if r in seen]
    matrix = np.zeros((len(order), len(classes)))
    support: dict[str, int] = {}
    for i, room in enumerate(order):
        members = [k for k in observed if room_types[k] == room]
        matrix[i] = (counts[members] > 0).mean(axis=0)
        support[str(room)] = len(members)
    provenance = {"provider": "data", "model": "room-type/class co-occurrence", "rooms_per_type": support}
    return Ontology(tuple(str(r) for r in order), tuple(classes), matrix, provenance)
