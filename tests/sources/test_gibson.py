"""Stanford 3D Scene Graph ``.npz`` loader: tiny files written in the test (well formed, damaged, crafted to run
code), and the real ones when present."""

from __future__ import annotations

import io
import os
import shlex
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.io.gibson import load_gibson, read_npz, scene_from_3dsg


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


# ----------------------------------------------------------------------------- no code runs, ever


class _Calls:
    """Pickles as a call of ``function(*args)``: what a crafted file uses to run code when unpickled."""

    def __init__(self, function: Any, *args: Any):
        self.function, self.args = function, args

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return self.function, self.args


def _crafted_npz(path: Path, marker: Path, via: str) -> Path:
    """A real-looking 3DSG file whose first room record, when unpickled, creates ``marker``."""
    if via == "exec":
        payload = _Calls(exec, f"open({str(marker)!r}, 'w').close()")
    else:
        payload = _Calls(os.system, f"touch {shlex.quote(str(marker))}")
    rooms = {1: payload, 2: _room(2, "kitchen", [2, 1.5, 1.25], [4, 3, 2.5])}
    return write_3dsg(path, rooms, {})


@pytest.mark.parametrize(("via", "name"), [("exec", r"builtins\.exec"), ("system", r"(posix|nt)\.system")])
def test_crafted_npz_runs_no_code(tmp_path: Path, via: str, name: str):
    marker = tmp_path / "pwned"
    crafted = _crafted_npz(tmp_path / "3DSceneGraph_Evil.npz", marker, via)
    with pytest.raises(BeliefSceneError, match=rf"Evil\.npz: refused to load: the file asks to run '{name}' \(only"):
        load_gibson(crafted)
    assert not marker.exists()
    np.load(crafted, allow_pickle=True)["output"]  # the old way: the file does run code
    assert marker.exists()


def test_convert_of_a_crafted_npz_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    marker = tmp_path / "pwned"
    crafted = _crafted_npz(tmp_path / "crafted.npz", marker, "exec")
    out = tmp_path / "x.json"
    assert main(["convert", str(crafted), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {crafted}: refused to load: the file asks to run")
    assert not marker.exists() and not out.exists()


def _same(a: Any, b: Any) -> bool:
    """Deep equality of unpickled data (dicts, lists, numpy arrays and scalars, NaN equal to NaN)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        if a.dtype != b.dtype or a.shape != b.shape:
            return False
        if a.dtype.hasobject:
            return _same(a.ravel().tolist(), b.ravel().tolist())
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    return bool(a == b or (a != a and b != b))


@pytest.mark.parametrize("name", ["Allensville", "Benevolence", "Collierville"])
def test_real_files_read_as_np_load_reads_them(shared_data: Path, name: str):
    """The restricted reader gives exactly what ``np.load(allow_pickle=True)`` gives (trusted files)."""
    path = shared_data / "gibson3dsg" / f"3DSceneGraph_{name}.npz"
    with np.load(path, allow_pickle=True) as archive:
        reference = archive["output"].item()
    data = read_npz(path)
    assert _same(data, reference)
    assert load_gibson(path) == scene_from_3dsg(reference, path)


# ----------------------------------------------------------------------------- damaged or foreign files


def _zip(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    return path


def _npy(value: Any) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, value, allow_pickle=True)
    return buffer.getvalue()


def _npz_of(path: Path, output: Any) -> Path:
    return _zip(path, {"output.npy": _npy(np.array(output, dtype=object) if not isinstance(output, np.ndarray)
                                          else output)})  # fmt: skip


@pytest.mark.parametrize(
    ("members", "problem"),
    [
        ({"readme.txt": b"hello"}, r"no 'output' array \(has \['readme\.txt'\]\)"),
        ({"output.npy": b"not an array at all"}, r"not a Stanford 3D Scene Graph \.npz file \(.*magic"),
        ({"output.npy": _npy(np.array({"room": {}}, dtype=object))[:-20]}, r"not a Stanford 3D Scene Graph \.npz"),
        ({"output.npy": b"\x93NUMPY\x09\x00" + b"x" * 60}, r"unknown \.npy version \(9, 0\)"),
    ],
    ids=["no-output", "not-npy", "truncated-pickle", "npy-version"],
)
def test_zip_that_is_not_a_3dsg_npz(tmp_path: Path, members: dict[str, bytes], problem: str):
    path = _zip(tmp_path / "foreign.npz", members)
    with pytest.raises(BeliefSceneError, match=rf"foreign\.npz: .*{problem}"):
        load_gibson(path)


def test_damaged_zip(tmp_path: Path, tiny_npz: Path):
    data = bytearray(tiny_npz.read_bytes())
    data[60:400] = bytes(340)  # inside the member's data: a bad CRC (or bad header) on reading
    path = tmp_path / "damaged.npz"
    path.write_bytes(bytes(data))
    with pytest.raises(BeliefSceneError, match=r"damaged\.npz: not a Stanford 3D Scene Graph \.npz"):
        load_gibson(path)


@pytest.mark.parametrize(
    ("output", "problem"),
    [
        (np.zeros(3), r"'output' is a float64 array, not a pickled dict"),
        (np.array([{"room": {}}, {"room": {}}], dtype=object), r"'output' holds 2 items, not one dict"),
        ("hello", r"'output' is not a dict with a 'room' table"),
        ({"room": [1, 2]}, r"'output' is not a dict with a 'room' table"),
        ({"room": {}, "object": [1, 2]}, r"'object' is not a table of objects \(type list\)"),
    ],
    ids=["numbers", "two-items", "string", "room-list", "object-list"],
)
def test_output_that_is_not_a_3dsg_dict(tmp_path: Path, output: Any, problem: str):
    path = _npz_of(tmp_path / "other.npz", output)
    with pytest.raises(BeliefSceneError, match=rf"other\.npz: not a 3D Scene Graph \.npz: {problem}"):
        load_gibson(path)


@pytest.mark.parametrize(
    ("table", "record", "where"),
    [("room", 5, r"room 1"), ("room", [1, 2], r"room 1"), ("object", "chair", r"object 1")],
)
def test_record_that_is_not_a_dict(tmp_path: Path, table: str, record: Any, where: str):
    tables: dict[str, dict[int, Any]] = {"room": {1: _room(1, "kitchen", [2, 1.5, 1.25], [4, 3, 2.5])}, "object": {}}
    tables[table][1] = record
    path = write_3dsg(tmp_path / "records.npz", tables["room"], tables["object"])
    kind = type(record).__name__
    with pytest.raises(BeliefSceneError, match=rf"records\.npz \({where}\): .*not a dict \(type {kind}\)"):
        load_gibson(path)


@pytest.mark.parametrize("parent", [[1], {"id": 1}, np.array([1, 2])], ids=["list", "dict", "array"])
def test_unhashable_parent_id(tmp_path: Path, parent: Any):
    rooms = {1: _room(1, "kitchen", [2, 1.5, 1.25], [4, 3, 2.5])}
    objects = {3: {**_object(3, "chair", [1, 1, 0.4], [0.5, 0.5, 0.8], 1), "parent_room": parent}}
    path = write_3dsg(tmp_path / "parents.npz", rooms, objects)
    with pytest.raises(BeliefSceneError, match=r"parents\.npz \(object 3\): parent_room is not a room id"):
        load_gibson(path)


def test_odd_values_in_records_are_skipped_with_a_warning(tmp_path: Path):
    rooms = {1: _room(1, "kitchen", [2, 1.5, 1.25], [4, 3, 2.5]), 2: {"location": [10**400, 0, 0], "size": [1, 1, 1]}}
    rooms[1]["floor_number"] = float("inf")
    objects = {3: {**_object(3, "chair", [1, 1, 0.4], [0.5, 0.5, 0.8], 1), "location": {"x": 1}}}
    path = write_3dsg(tmp_path / "odd.npz", rooms, objects)
    issues = Issues()
    with pytest.warns(BeliefSceneWarning):
        scene = load_gibson(path, issues)
    assert [r.id for r in scene.rooms] == ["r1"] and scene.rooms[0].level == 0
    assert issues.counts == {"bad room": 1, "bad object": 1}
