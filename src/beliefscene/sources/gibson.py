"""Stanford 3D Scene Graph (Gibson) ``.npz`` -> SceneGraph.

The file holds one pickled dict, ``np.load(f, allow_pickle=True)["output"].item()``, with
``building``, ``room`` (id -> {scene_category, location, size, floor_number, ...}) and ``object``
(id -> {class_, location, size, parent_room, ...}). Coordinates are metres, z up; ``location`` is a
box centre and ``size`` its full extent, so a room is the box ``location +- size / 2`` and an object
is axis aligned (yaw 0). ``floor_number`` is a letter (``"A"`` = level 0) or a number.

Loading unpickles the file: open only files from a source you trust.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.errors import BeliefSceneError, Issues
from beliefscene.labels import map_label, map_room_type
from beliefscene.scene import Bounds, ObjectNode, Room, SceneGraph, Vec3
from beliefscene.scene_io import validate_scene
from beliefscene.sources.common import adjacency_edges


def read_npz(path: str | Path) -> dict[str, Any]:
    """The scene-graph dict of a 3DSG ``.npz``; BeliefSceneError when the file is not one."""
    path = Path(path)
    if not path.is_file():
        raise BeliefSceneError("file not found" if not path.exists() else "not a file", path)
    if not zipfile.is_zipfile(path):
        raise BeliefSceneError("not a Stanford 3D Scene Graph .npz file (not a zip archive)", path)
    try:
        with np.load(path, allow_pickle=True) as archive:
            if "output" not in archive.files:
                raise BeliefSceneError(f"not a 3D Scene Graph .npz: no 'output' array (has {archive.files})", path)
            data = archive["output"].item()
    except BeliefSceneError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, pickle.UnpicklingError) as error:
        raise BeliefSceneError(f"not a Stanford 3D Scene Graph .npz file ({error})", path) from None
    if not isinstance(data, dict) or not isinstance(data.get("room"), dict):
        raise BeliefSceneError("not a 3D Scene Graph .npz: 'output' is not a dict with a 'room' table", path)
    return data


def _vec3(value: Any, what: str) -> Vec3:
    """Three floats from an array-like; ValueError naming ``what`` otherwise."""
    try:
        x, y, z = (float(v) for v in np.asarray(value, dtype=float).reshape(3))
    except (TypeError, ValueError):
        raise ValueError(f"{what} is not three numbers: {value!r}") from None
    return (x, y, z)


def _level(floor: Any) -> int:
    """Level index of a 3DSG ``floor_number``: ``"A"`` -> 0, ``"B"`` -> 1, a number -> itself."""
    if isinstance(floor, str) and len(floor) == 1 and floor.isalpha():
        return ord(floor.upper()) - ord("A")
    try:
        return int(floor)
    except (TypeError, ValueError):
        return 0


def _room(key: Any, record: dict[str, Any]) -> Room:
    """A room from its 3DSG record (ValueError when its box is missing or not numbers)."""
    centre = _vec3(record.get("location"), "location")
    size = _vec3(record.get("size"), "size")
    lo = (centre[0] - size[0] / 2, centre[1] - size[1] / 2, centre[2] - size[2] / 2)
    hi = (centre[0] + size[0] / 2, centre[1] + size[1] / 2, centre[2] + size[2] / 2)
    category = record.get("scene_category")
    room_type = map_room_type(str(category)) if category is not None else None
    return Room(f"r{record.get('id', key)}", Bounds(lo, hi), room_type, _level(record.get("floor_number")))


def _object(key: Any, record: dict[str, Any]) -> ObjectNode:
    """An object from its 3DSG record (ValueError when its class or position is missing)."""
    raw = str(record.get("class_") or "").strip()
    if not raw:
        raise ValueError("object has no class_")
    position = _vec3(record.get("location"), "location")
    size = _vec3(record["size"], "size") if record.get("size") is not None else None
    return ObjectNode(f"o{record.get('id', key)}", map_label(raw) or raw, position, size, raw_label=raw)


def load_gibson(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Load one building of the Stanford 3D Scene Graph as a validated SceneGraph (``r<id>``, ``o<id>``)."""
    path = Path(path)
    issues = issues if issues is not None else Issues()
    data = read_npz(path)
    rooms: dict[Any, Room] = {}
    for key, record in data["room"].items():
        try:
            rooms[key] = _room(key, record)
        except ValueError as error:
            issues.report("bad room", str(error), path, f"room {key}")
    objects: dict[Any, list[ObjectNode]] = {key: [] for key in rooms}
    for key, record in (data.get("object") or {}).items():
        parent = record.get("parent_room")
        if parent not in rooms:
            issues.report("object without room", f"parent_room {parent!r} is not a room of the file", path,
                          f"object {key}")  # fmt: skip
            continue
        try:
            objects[parent].append(_object(key, record))
        except ValueError as error:
            issues.report("bad object", str(error), path, f"object {key}")
    room_list = [Room(r.id, r.bounds, r.type, r.level, tuple(objects[k])) for k, r in rooms.items()]
    building = data.get("building") or {}
    name = str(building.get("name") or path.stem.removeprefix("3DSceneGraph_"))
    meta: dict[str, object] = {"path": str(path)}
    scene = SceneGraph(name, tuple(room_list), source="gibson", edges=adjacency_edges(room_list), meta=meta)
    return validate_scene(scene, path, issues)
