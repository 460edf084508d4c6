"""Scene JSON (``beliefscene.scene/1``): load, validate, save. The schema ships in the package.

Limits (documented numbers; past them a value is rejected with one line naming the file and where):

- ``MAX_COORDINATE_M``: every coordinate and size lies within +-1e5 m (100 km); NaN and infinity are
  rejected wherever a number is read (bounds, positions, sizes, yaw, polygons, probabilities).
- ``MAX_ROOMS`` rooms, ``MAX_EDGES`` edges and ``MAX_CANDIDATES`` blind-node candidates per building,
  ``MAX_OBJECTS_PER_ROOM`` objects and ``MAX_POLYGON_VERTICES`` polygon vertices per room: one error past
  them, before the file is validated further (``check_sizes``).
- ``MAX_BLIND_COUNT``: a blind node's ``count`` is capped at 100 instances and a room's blind nodes at
  ``MAX_BLIND_PER_ROOM`` = 256 instances in all (with a warning), so placing blind nodes stays fast.
- ``MAX_GRID``: a ``cell`` index lies in ``[0, MAX_GRID)``, and inside the grid of the model that places
  the scene (``check_cells``, an error).
- ``MAX_DEPTH``: JSON nested deeper than 64 levels is refused (the format needs 6).
- ``core.limits.MAX_LABEL_CHARS``: a longer label is cut to 200 characters (one warning for all of them),
  so label parsing stays fast; ``core.limits.MAX_INPUT_BYTES``: a larger file is not read.

A room id may appear once; a repeated room is skipped with a warning. Output JSON never holds NaN.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import jsonschema

from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.files import MAX_DEPTH, atomic_write_json, one_line, read_json
from beliefscene.core.grid import MAX_GRID
from beliefscene.core.labels import lookup_label
from beliefscene.core.limits import MAX_LABEL_CHARS, cut_label
from beliefscene.core.scene import BlindNode, Bounds, Candidate, ObjectNode, Room, SceneGraph

FORMAT = "beliefscene.scene/1"
OUTSIDE_TOLERANCE_M = 0.25
"""An object centre may lie this far outside its room's XY bounds before it is rejected."""
MAX_COORDINATE_M = 1e5
"""Largest absolute coordinate or size accepted (metres); beyond it a value is rejected like NaN."""
MAX_ROOMS = 10_000
"""Most rooms accepted in one building: `search` on 10 000 rooms peaks at 1.6 GB, 16 CPU s (20 000: 2.8 GB)."""
MAX_OBJECTS_PER_ROOM = 5000
"""Most objects accepted in one room."""
MAX_EDGES = 200_000
"""Most room-room edges accepted in one building (20 per room at ``MAX_ROOMS``)."""
MAX_CANDIDATES = 100_000
"""Most candidate placements (``blind[].candidates``) accepted in one building, all blind nodes together."""
MAX_POLYGON_VERTICES = 10_000
"""Most vertices accepted in one room's polygon."""
MAX_BLIND_COUNT = 100
"""Most instances one blind node may ask for; a larger ``count`` is capped with a warning."""
MAX_BLIND_PER_ROOM = 256
"""Most blind instances (the sum of ``count``) of one room; the counts past it are capped with a warning."""

_Labelled = TypeVar("_Labelled", ObjectNode, BlindNode)


@lru_cache(maxsize=1)
def scene_schema() -> dict[str, Any]:
    """The JSON Schema of the scene format."""
    text = resources.files("beliefscene").joinpath("resources/scene.schema.json").read_text("utf-8")
    return dict(json.loads(text))


def _finite(values: Any) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _within(values: Any, bound: float = MAX_COORDINATE_M) -> bool:
    """Every value a finite number of magnitude at most ``bound`` (False for NaN)."""
    return all(isinstance(v, (int, float)) and -bound <= v <= bound for v in values)


def _cell_ok(cell: tuple[int, int], grid: int = MAX_GRID) -> bool:
    return all(0 <= v < grid for v in cell)


def _check_object(obj: ObjectNode, room: Room, path: str | Path, issues: Issues) -> bool:
    """Whether an object is usable; reports why not."""
    where = f"room {room.id}, object {obj.id}"
    if not _finite(obj.position) or (obj.size is not None and not _finite(obj.size)):
        issues.report("non-finite object", "object position or size is NaN or infinite", path, where)
        return False
    if not _finite([obj.yaw]):
        issues.report("non-finite object", "object yaw is NaN or infinite", path, where)
        return False
    if not _within(obj.position) or (obj.size is not None and not _within(obj.size)):
        problem = f"object position or size beyond +-{MAX_COORDINATE_M:g} m"
        issues.report("coordinate out of range", problem, path, where)
        return False
    if not room.bounds.contains_xy(obj.position[0], obj.position[1], OUTSIDE_TOLERANCE_M):
        issues.report("object outside room", f"object centre {obj.position[:2]} lies outside its room", path, where)
        return False
    if obj.size is not None and min(obj.size) < 0:
        issues.report("negative size", "object size is negative", path, where)
        return False
    return True


def _check_candidates(node: BlindNode) -> bool:
    return all(
        _within(c.position) and _cell_ok(c.cell) and _finite([c.probability]) and 0 <= c.probability <= 1
        for c in node.candidates
    )


def _check_blind(node: BlindNode, room: Room, path: str | Path, issues: Issues) -> BlindNode | None:
    """A blind node made usable (count capped, a bad position, cell or candidates dropped), or None."""
    where = f"room {room.id}, blind node {node.label}"
    if node.probability is not None and not (_finite([node.probability]) and 0 <= node.probability <= 1):
        issues.report("bad blind node", "blind node probability is NaN or outside [0, 1]; skipped", path, where)
        return None
    if node.position is not None and not _finite(node.position):
        issues.report("bad blind node", "blind node position is NaN or infinite; skipped", path, where)
        return None
    if node.count > MAX_BLIND_COUNT:
        problem = f"blind node count {node.count} is over the limit of {MAX_BLIND_COUNT}; capped at {MAX_BLIND_COUNT}"
        issues.report("blind count capped", problem, path, where)
        node = replace(node, count=MAX_BLIND_COUNT)
    if node.position is not None and not (
        _within(node.position) and room.bounds.contains_xy(node.position[0], node.position[1], OUTSIDE_TOLERANCE_M)
    ):
        problem = f"blind node position {list(node.position[:2])} lies outside its room; it will be placed anew"
        issues.report("blind node outside room", problem, path, where)
        node = replace(node, position=None, cell=None, candidates=())
    if node.cell is not None and not _cell_ok(node.cell):
        problem = f"blind node cell {list(node.cell)} is outside [0, {MAX_GRID}); cell dropped"
        issues.report("bad blind cell", problem, path, where)
        node = replace(node, cell=None)
    if node.size is not None and not (_finite(node.size) and _within(node.size) and _finite([node.yaw])):
        issues.report("bad blind node", "blind node size or yaw is NaN or out of range; dropped", path, where)
        node = replace(node, size=None, yaw=0.0)
    if node.candidates and not _check_candidates(node):
        issues.report("bad blind candidates", "blind node candidates hold bad values; dropped", path, where)
        node = replace(node, candidates=())
    return node


def _check_polygon(room: Room, path: str | Path, issues: Issues) -> Room:
    """The room, its polygon dropped (with a warning) when a vertex is NaN, infinite or out of range."""
    if not room.polygon or all(_within(p) for p in room.polygon):
        return room
    problem = f"room polygon has a NaN, infinite or out-of-range (> {MAX_COORDINATE_M:g} m) vertex; polygon dropped"
    issues.report("bad polygon", problem, path, f"room {room.id}")
    return replace(room, polygon=None)


def _check_room(room: Room, path: str | Path, issues: Issues) -> Room | None:
    """The room with its bad objects and blind nodes dropped, or None when the room itself is unusable."""
    where = f"room {room.id}"
    corners = (*room.bounds.min, *room.bounds.max)
    if not _finite(corners):
        issues.report("non-finite room bounds", "room bounds are NaN or infinite", path, where)
        return None
    if not _within(corners):
        issues.report("coordinate out of range", f"room bounds beyond +-{MAX_COORDINATE_M:g} m", path, where)
        return None
    if min(room.bounds.size[:2]) <= 1e-6:
        issues.report("zero-area room", "room has zero floor area", path, where)
        return None
    if len(room.objects) > MAX_OBJECTS_PER_ROOM:
        raise BeliefSceneError(
            f"{len(room.objects)} objects: more than the limit of {MAX_OBJECTS_PER_ROOM} per room", path, where
        )
    room = _check_polygon(room, path, issues)
    objects = []
    for obj in room.objects:
        if not _check_object(obj, room, path, issues):
            continue
        if lookup_label(obj.label) is None:  # known non-classes ("wall", "light") are not unknown
            issues.unknown_labels[obj.label] += 1
        objects.append(obj)
    blind = [node for node in (_check_blind(b, room, path, issues) for b in room.blind) if node is not None]
    return replace(room, objects=tuple(objects), blind=_cap_blind(blind, room, path, issues))


def _cap_blind(blind: list[BlindNode], room: Room, path: str | Path, issues: Issues) -> tuple[BlindNode, ...]:
    """The blind nodes with their counts cut so the room asks for at most ``MAX_BLIND_PER_ROOM`` instances."""
    if sum(node.count for node in blind) <= MAX_BLIND_PER_ROOM:
        return tuple(blind)
    problem = f"the blind nodes ask for more than {MAX_BLIND_PER_ROOM} instances in one room; later counts capped"
    issues.report("blind count capped", problem, path, f"room {room.id}")
    kept, budget = [], MAX_BLIND_PER_ROOM
    for node in blind:
        if budget > 0:
            kept.append(replace(node, count=min(node.count, budget)))
            budget -= kept[-1].count
    return tuple(kept)


def _cut(node: _Labelled, cut: list[str]) -> _Labelled:
    """``node`` with its ``label`` and ``raw_label`` cut to ``MAX_LABEL_CHARS`` (each cut one goes to ``cut``)."""
    label, raw = node.label, node.raw_label
    if len(label) <= MAX_LABEL_CHARS and (raw is None or len(raw) <= MAX_LABEL_CHARS):
        return node
    cut.append(label if len(label) > MAX_LABEL_CHARS else str(raw))
    return replace(node, label=cut_label(label), raw_label=None if raw is None else cut_label(raw))


def _cut_labels(scene: SceneGraph, path: str | Path, issues: Issues) -> SceneGraph:
    """The scene with every label over ``MAX_LABEL_CHARS`` cut to it, with one warning for them all."""
    cut: list[str] = []
    rooms = tuple(
        replace(room, objects=tuple(_cut(o, cut) for o in room.objects), blind=tuple(_cut(b, cut) for b in room.blind))
        for room in scene.rooms
    )
    if not cut:
        return scene
    first = ", ".join(repr(label[:24] + "...") for label in cut[:3])
    problem = f"{len(cut)} labels longer than the limit of {MAX_LABEL_CHARS} characters were cut to it ({first})"
    issues.report("label cut", problem, path)
    return replace(scene, rooms=rooms)


def check_sizes(rooms: int, edges: int, candidates: int, polygon_vertices: int, path: str | Path) -> None:
    """BeliefSceneError naming the limit when a building has more than ``MAX_ROOMS`` rooms, ``MAX_EDGES``
    edges or ``MAX_CANDIDATES`` candidates, or a room more than ``MAX_POLYGON_VERTICES`` polygon vertices
    (``polygon_vertices``: the most of one room)."""
    for count, limit, what in (
        (rooms, MAX_ROOMS, "rooms: more than the limit of {} per building"),
        (edges, MAX_EDGES, "edges: more than the limit of {} per building"),
        (candidates, MAX_CANDIDATES, "blind-node candidates: more than the limit of {} per building"),
        (polygon_vertices, MAX_POLYGON_VERTICES, "vertices in one room polygon: more than the limit of {}"),
    ):
        if count > limit:
            raise BeliefSceneError(f"{count} {what.format(limit)}", path)


def _raw_sizes(data: dict[str, Any]) -> tuple[int, int, int, int]:
    """``check_sizes``'s counts of parsed scene JSON (malformed parts count 0: the schema reports them)."""

    def items(value: Any, key: str) -> list[Any]:
        found = value.get(key) if isinstance(value, dict) else None
        return found if isinstance(found, list) else []

    rooms = items(data, "rooms")
    candidates = sum(len(items(b, "candidates")) for r in rooms for b in items(r, "blind"))
    vertices = max((len(items(r, "polygon")) for r in rooms), default=0)
    return len(rooms), len(items(data, "edges")), candidates, vertices


def validate_scene(scene: SceneGraph, path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Check a scene's geometry and labels; drop what is bad with a warning (or raise when strict).

    Rejected: NaN/inf or out-of-range (``MAX_COORDINATE_M``) numbers, zero-area rooms, objects whose
    centre lies outside their room, repeated room ids; blind nodes are fixed where they can be (see
    ``_check_blind``). Unknown labels (not in the synonym table) are kept and counted in
    ``issues.unknown_labels``. An empty building (no usable room) and a building past ``check_sizes`` or
    with more than ``MAX_OBJECTS_PER_ROOM`` objects in a room are always errors.
    """
    issues = issues or Issues()
    candidates = sum(len(b.candidates) for r in scene.rooms for b in r.blind)
    vertices = max((len(r.polygon or ()) for r in scene.rooms), default=0)
    check_sizes(len(scene.rooms), len(scene.edges), candidates, vertices, path)
    scene = _cut_labels(scene, path, issues)
    rooms: list[Room] = []
    seen: set[str] = set()
    for room in scene.rooms:
        if room.id in seen:
            problem = f"room id {room.id!r} appears more than once; the repeat is skipped"
            issues.report("duplicate room id", problem, path, f"room {room.id}")
            continue
        seen.add(room.id)
        checked = _check_room(room, path, issues)
        if checked is not None:
            rooms.append(checked)
    if not rooms:
        raise BeliefSceneError("empty building: no room with usable bounds", path)
    ids = {room.id for room in rooms}
    edges = tuple((a, b) for a, b in scene.edges if a in ids and b in ids)
    return replace(scene, rooms=tuple(rooms), edges=edges)


def check_cells(scene: SceneGraph, grid: int) -> None:
    """Raise when a blind node's ``cell`` lies outside the ``grid`` x ``grid`` heatmaps of a model."""
    for room in scene.rooms:
        for node in room.blind:
            if node.cell is not None and not _cell_ok(node.cell, grid):
                where = f"room {room.id}, blind node {node.label}"
                problem = f"blind node cell {list(node.cell)} is outside the model's {grid} x {grid} grid"
                path = scene.meta.get("path")
                raise BeliefSceneError(problem, str(path) if path is not None else None, where)


def _float(value: Any) -> float:
    """``float(value)``; an integer too large for a float becomes +-inf (rejected by validation)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def _vec3(values: list[float]) -> tuple[float, float, float]:
    return (_float(values[0]), _float(values[1]), _float(values[2]))


def _cell(values: list[int]) -> tuple[int, int]:
    return (int(values[0]), int(values[1]))


def _by_meaning(d: dict[str, Any]) -> tuple[str, str | None, float | None]:
    """(label, raw_label, class_similarity) of an entry; an entry whose ``class`` was mapped by meaning
    (``class`` and ``class_similarity`` present) reads back as ``label = class``, ``raw_label = label``."""
    target, similarity = d.get("class"), d.get("class_similarity")
    if isinstance(target, str) and isinstance(similarity, (int, float)) and not isinstance(similarity, bool):
        return target, d["label"], _float(similarity)
    return d["label"], d.get("raw_label"), None


def _object(o: dict[str, Any]) -> ObjectNode:
    label, raw_label, similarity = _by_meaning(o)
    return ObjectNode(
        id=str(o["id"]),
        label=label,
        position=_vec3(o["position"]),
        size=_vec3(o["size"]) if "size" in o else None,
        yaw=_float(o.get("yaw", 0.0)),
        raw_label=raw_label,
        class_similarity=similarity,
    )


def _blind(b: dict[str, Any]) -> BlindNode:
    label, raw_label, similarity = _by_meaning(b)
    return BlindNode(
        label=label,
        raw_label=raw_label,
        class_similarity=similarity,
        count=int(b.get("count", 1)),
        probability=_float(b["probability"]) if b.get("probability") is not None else None,
        position=_vec3(b["position"]) if "position" in b else None,
        cell=_cell(b["cell"]) if "cell" in b else None,
        size=_vec3(b["size"]) if "size" in b else None,
        yaw=_float(b.get("yaw", 0.0)),
        candidates=tuple(
            Candidate(position=_vec3(c["position"]), cell=_cell(c["cell"]), probability=_float(c["probability"]))
            for c in b.get("candidates", [])
        ),
    )


def _room(r: dict[str, Any]) -> Room:
    return Room(
        id=r["id"],
        bounds=Bounds(_vec3(r["bounds"]["min"]), _vec3(r["bounds"]["max"])),
        type=r.get("type"),
        level=int(r.get("level", 0)),
        objects=tuple(_object(o) for o in r.get("objects", [])),
        blind=tuple(_blind(b) for b in r.get("blind", [])),
        polygon=tuple((_float(p[0]), _float(p[1])) for p in r["polygon"]) if r.get("polygon") else None,
    )


def scene_from_dict(data: dict[str, Any], path: str | Path = "<scene>") -> SceneGraph:
    """Build a SceneGraph from parsed scene JSON; raises BeliefSceneError naming the bad field."""
    if not isinstance(data, dict):
        raise BeliefSceneError(f"scene JSON must be an object, not {type(data).__name__}", path)
    check_sizes(*_raw_sizes(data), path)
    try:
        jsonschema.validate(data, scene_schema())
    except jsonschema.ValidationError as error:
        where = "/".join(str(p) for p in error.absolute_path) or "top level"
        raise BeliefSceneError(f"invalid scene JSON: {one_line(error.message)}", path, where) from None
    except RecursionError:
        raise BeliefSceneError(f"JSON nested too deeply (more than {MAX_DEPTH} levels)", path) from None
    building = data.get("building", {})
    return SceneGraph(
        id=str(building.get("id", Path(str(path)).stem)),
        source=str(building.get("source", "json")),
        rooms=tuple(_room(r) for r in data["rooms"]),
        edges=tuple((str(a), str(b)) for a, b in data.get("edges", [])),
        meta={"path": str(path)},
    )


def load_scene(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Read and validate a scene JSON file."""
    data = read_json(path, "scene JSON")
    if not isinstance(data, dict):
        raise BeliefSceneError("scene JSON must be an object", path)
    return validate_scene(scene_from_dict(data, path), path, issues)


def _meaning_fields(given: str, target: str, similarity: float | None) -> dict[str, Any]:
    """``label`` as given, plus ``class`` and ``class_similarity`` where it was mapped by meaning (DESIGN 8)."""
    fields: dict[str, Any] = {"label": given, "class": target}
    if similarity is not None:
        fields["class_similarity"] = round(float(similarity), 4)
    return fields


def scene_to_dict(scene: SceneGraph) -> dict[str, Any]:
    """The scene as JSON-ready data (optional fields only where set)."""
    rooms = []
    for room in scene.rooms:
        r: dict[str, Any] = {"id": room.id}
        if room.type is not None:
            r["type"] = room.type
        r["level"] = room.level
        r["bounds"] = {"min": list(room.bounds.min), "max": list(room.bounds.max)}
        if room.polygon:
            r["polygon"] = [list(p) for p in room.polygon]
        objs = []
        for o in room.objects:
            d: dict[str, Any] = {"id": o.id, "label": o.label, "position": [round(v, 4) for v in o.position]}
            if o.size is not None:
                d["size"] = [round(v, 4) for v in o.size]
            if o.yaw:
                d["yaw"] = round(o.yaw, 5)
            if o.class_similarity is not None and o.raw_label is not None:
                d.update(_meaning_fields(o.raw_label, o.label, o.class_similarity))
            elif o.raw_label is not None and o.raw_label != o.label:
                d["raw_label"] = o.raw_label
            objs.append(d)
        r["objects"] = objs
        blinds = []
        for b in room.blind:
            bd: dict[str, Any] = {"label": b.label, "count": b.count}
            if b.raw_label is not None:
                bd.update(_meaning_fields(b.raw_label, b.label, b.class_similarity))
            if b.probability is not None:
                bd["probability"] = round(float(b.probability), 4)
            if b.position is not None:
                bd["position"] = [round(v, 4) for v in b.position]
            if b.cell is not None:
                bd["cell"] = list(b.cell)
            if b.position is not None and b.size is not None:  # the box it was placed as (DESIGN 8: added keys)
                bd["size"] = [round(v, 4) for v in b.size]
                bd["yaw"] = round(b.yaw, 5)
            if b.candidates:
                bd["candidates"] = [
                    {"position": [round(v, 4) for v in c.position], "cell": list(c.cell),
                     "probability": round(c.probability, 5)}
                    for c in b.candidates
                ]  # fmt: skip
            blinds.append(bd)
        if blinds:
            r["blind"] = blinds
        rooms.append(r)
    return {
        "format": FORMAT,
        "building": {"id": scene.id, "source": scene.source},
        "rooms": rooms,
        "edges": [list(e) for e in scene.edges],
    }


def save_scene(scene: SceneGraph, path: str | Path) -> None:
    """Write a scene JSON file atomically."""
    atomic_write_json(path, scene_to_dict(scene))
