"""Stanford 3D Scene Graph ``.npz`` loader: a tiny file written in the test, and the real one when present."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from beliefscene.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.sources.gibson import load_gibson


def _room(rid: int, category: str, location: list[float], size: list[float], floor: str = "A") -> dict[str, Any]:
    return {"id": rid, "scene_category": category, "location": np.array(location), "size": np.array(size),
            "floor_number": floor, "parent_building": 7}  # fmt: skip


def _object(oid: int, cls: str, location: list[float], size: list[float], room: int) -> dict[str, Any]:
    return {"id": oid, "class_": cls, "location": np.array(location), "size": np.array(size), "parent_room": room}


def write_3dsg(path: Path, rooms: dict[int, Any], objects: dict[int, Any]) -> Path:
    """A file laid out like the Stanford 3DSG release: one pickled dict in the array ``output``."""
    data = {"building": {"id": 7, "name": "Tiny", "num_floors": 1}, "room": rooms, "object": objects}
    np.savez(path, output=np.array(data, dtype=object))
    return path


@pytest.fixture
def tiny_npz(tmp_path: Path) -> Path:
    rooms = {1: _room(1, "kitchen", [2, 1.5, 1.25], [4, 3, 2.5]), 2: _room(2, "corridor", [5, 1.5, 1.25], [2, 3, 2.5])}
    objects = {
        1: _object(1, "refrigerator", [0.5, 2.5, 0.9], [0.8, 0.7, 1.8], 1),
        2: _object(2, "potted plant", [3.5, 0.5, 0.3], [0.3, 0.3, 0.6], 1),
        3: _object(3, "apple", [2, 1.5, 0.9], [0.1, 0.1, 0.1], 1),
        4: _object(4, "couch", [5, 1.5, 0.4], [0.9, 2.0, 0.8], 9),
    }
    return write_3dsg(tmp_path / "3DSceneGraph_Tiny.npz", rooms, objects)


def test_tiny_rooms_are_location_plus_minus_half_size(tiny_npz: Path):
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match=r"object 4\): parent_room 9"):
        scene = load_gibson(tiny_npz, issues)
    assert scene.id == "Tiny" and scene.source == "gibson"
    kitchen, corridor = scene.rooms
    assert (kitchen.id, kitchen.type, kitchen.level) == ("r1", "kitchen", 0)
    assert kitchen.bounds.min == (0.0, 0.0, 0.0) and kitchen.bounds.max == (4.0, 3.0, 2.5)
    assert corridor.type == "hallway"
    assert scene.edges == (("r1", "r2"),)
    labels = [(o.id, o.label, o.raw_label) for o in kitchen.objects]
    assert labels == [("o1", "refrigerator", "refrigerator"), ("o2", "plant", "potted plant"), ("o3", "apple", "apple")]
    assert kitchen.objects[0].size == (0.8, 0.7, 1.8) and kitchen.objects[0].yaw == 0.0
    assert issues.counts == {"object without room": 1} and dict(issues.unknown_labels) == {"apple": 1}


def test_not_an_npz_file_is_one_clear_error(tmp_path: Path):
    bad = tmp_path / "scene.npz"
    bad.write_text("hello\n")
    with pytest.raises(BeliefSceneError, match=r"scene\.npz: not a Stanford 3D Scene Graph \.npz"):
        load_gibson(bad)


def test_npz_without_output_array(tmp_path: Path):
    path = tmp_path / "other.npz"
    np.savez(path, grid=np.zeros(3))
    with pytest.raises(BeliefSceneError, match=r"other\.npz: not a 3D Scene Graph \.npz: no 'output' array"):
        load_gibson(path)


def test_missing_file(tmp_path: Path):
    with pytest.raises(BeliefSceneError, match=r"missing\.npz: file not found"):
        load_gibson(tmp_path / "missing.npz")


def test_real_building(shared_data: Path):
    issues = Issues()
    with warnings.catch_warnings():
        warnings.simplefilter("error", BeliefSceneWarning)  # the real file loads without a single warning
        scene = load_gibson(shared_data / "gibson3dsg" / "3DSceneGraph_Allensville.npz", issues)
    assert scene.id == "Allensville" and len(scene.rooms) == 11 and scene.num_objects == 33
    types = sorted(r.type or "" for r in scene.rooms)
    assert types == sorted(["bathroom"] * 2 + ["bedroom"] * 2 + ["hallway"] * 3
                           + ["dining_room", "kitchen", "living_room", "entryway"])  # fmt: skip
    labels = sorted(o.label for r in scene.rooms for o in r.objects)
    assert labels.count("vase") == 9 and labels.count("plant") == 3 and labels.count("sofa") == 1
    assert dict(issues.unknown_labels) == {"bowl": 2, "apple": 2}
    heights = [r.bounds.size[2] for r in scene.rooms]
    assert all(2.0 < h < 3.0 for h in heights)  # z is up: every room is a storey high
