"""Scene JSON (``beliefscene.scene/1``): load, validate, save. The schema ships in the package."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema

from beliefscene.errors import BeliefSceneError, Issues
from beliefscene.files import atomic_write_text
from beliefscene.labels import lookup_label
from beliefscene.scene import BlindNode, Bounds, Candidate, ObjectNode, Room, SceneGraph

FORMAT = "beliefscene.scene/1"
OUTSIDE_TOLERANCE_M = 0.25
"""An object centre may lie this far outside its room's XY bounds before it is rejected."""


@lru_cache(maxsize=1)
def scene_schema() -> dict[str, Any]:
    """The JSON Schema of the scene format."""
    text = resources.files("beliefscene").joinpath("resources/scene.schema.json").read_text("utf-8")
    return dict(json.loads(text))


def _finite(values: Any) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def validate_scene(scene: SceneGraph, path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Check a scene's geometry and labels; drop what is bad with a warning (or raise when strict).

    Rejected: NaN/inf coordinates, zero-area rooms, objects whose centre lies outside their room.
    Unknown labels (not in the synonym table) are kept and counted in ``issues.unknown_labels``.
    An empty building (no usable room) is always an error.
    """
    issues = issues or Issues()
    rooms: list[Room] = []
    for room in scene.rooms:
        where = f"room {room.id}"
        if not (_finite(room.bounds.min) and _finite(room.bounds.max)):
            issues.report("non-finite room bounds", "room bounds are NaN or infinite", path, where)
            continue
        if min(room.bounds.size[:2]) <= 1e-6:
            issues.report("zero-area room", "room has zero floor area", path, where)
            continue
        objects: list[ObjectNode] = []
        for obj in room.objects:
            owhere = f"room {room.id}, object {obj.id}"
            if not _finite(obj.position) or (obj.size is not None and not _finite(obj.size)):
                issues.report("non-finite object", "object position or size is NaN or infinite", path, owhere)
                continue
            if not room.bounds.contains_xy(obj.position[0], obj.position[1], OUTSIDE_TOLERANCE_M):
                issues.report(
                    "object outside room", f"object centre {obj.position[:2]} lies outside its room", path, owhere
                )
                continue
            if obj.size is not None and min(obj.size) < 0:
                issues.report("negative size", "object size is negative", path, owhere)
                continue
            if lookup_label(obj.label) is None:  # known non-classes ("wall", "light") are not unknown
                issues.unknown_labels[obj.label] += 1
            objects.append(obj)
        rooms.append(replace(room, objects=tuple(objects)))
    if not rooms:
        raise BeliefSceneError("empty building: no room with usable bounds", path)
    ids = {room.id for room in rooms}
    edges = tuple((a, b) for a, b in scene.edges if a in ids and b in ids)
    return replace(scene, rooms=tuple(rooms), edges=edges)


def _vec3(values: list[float]) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def scene_from_dict(data: dict[str, Any], path: str | Path = "<scene>") -> SceneGraph:
    """Build a SceneGraph from parsed scene JSON; raises BeliefSceneError naming the bad field."""
    try:
        jsonschema.validate(data, scene_schema())
    except jsonschema.ValidationError as error:
        where = "/".join(str(p) for p in error.absolute_path) or "top level"
        raise BeliefSceneError(f"invalid scene JSON: {error.message}", path, where) from None
    rooms = []
    for r in data["rooms"]:
        objects = tuple(
            ObjectNode(
                id=str(o["id"]),
                label=o["label"],
                position=_vec3(o["position"]),
                size=_vec3(o["size"]) if "size" in o else None,
                yaw=float(o.get("yaw", 0.0)),
                raw_label=o.get("raw_label"),
            )
            for o in r.get("objects", [])
        )
        blind = tuple(
            BlindNode(
                label=b["label"],
                count=int(b.get("count", 1)),
                probability=b.get("probability"),
                position=_vec3(b["position"]) if "position" in b else None,
                cell=(int(b["cell"][0]), int(b["cell"][1])) if "cell" in b else None,
                candidates=tuple(
                    Candidate(
                        position=_vec3(c["position"]),
                        cell=(int(c["cell"][0]), int(c["cell"][1])),
                        probability=float(c["probability"]),
                    )
                    for c in b.get("candidates", [])
                ),
            )
            for b in r.get("blind", [])
        )
        polygon = tuple((float(p[0]), float(p[1])) for p in r["polygon"]) if r.get("polygon") else None
        rooms.append(
            Room(
                id=r["id"],
                bounds=Bounds(_vec3(r["bounds"]["min"]), _vec3(r["bounds"]["max"])),
                type=r.get("type"),
                level=int(r.get("level", 0)),
                objects=objects,
                blind=blind,
                polygon=polygon,
            )
        )
    building = data.get("building", {})
    return SceneGraph(
        id=str(building.get("id", Path(str(path)).stem)),
        source=str(building.get("source", "json")),
        rooms=tuple(rooms),
        edges=tuple((str(a), str(b)) for a, b in data.get("edges", [])),
        meta={"path": str(path)},
    )


def load_scene(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Read and validate a scene JSON file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text("utf-8"))
    except FileNotFoundError:
        raise BeliefSceneError("file not found", path) from None
    except json.JSONDecodeError as error:
        raise BeliefSceneError(f"not valid JSON: {error.msg}", path, f"line {error.lineno}") from None
    if not isinstance(data, dict):
        raise BeliefSceneError("scene JSON must be an object", path)
    return validate_scene(scene_from_dict(data, path), path, issues)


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
            if o.raw_label is not None and o.raw_label != o.label:
                d["raw_label"] = o.raw_label
            objs.append(d)
        r["objects"] = objs
        blinds = []
        for b in room.blind:
            bd: dict[str, Any] = {"label": b.label, "count": b.count}
            if b.probability is not None:
                bd["probability"] = round(float(b.probability), 4)
            if b.position is not None:
                bd["position"] = [round(v, 4) for v in b.position]
            if b.cell is not None:
                bd["cell"] = list(b.cell)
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
    atomic_write_text(path, json.dumps(scene_to_dict(scene), indent=1) + "\n")
