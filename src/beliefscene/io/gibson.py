"""Stanford 3D Scene Graph (Gibson) ``.npz`` -> SceneGraph.

The file is a zip with one member ``output.npy``: a 0-d object array holding one pickled dict with
``building``, ``room`` (id -> {scene_category, location, size, floor_number, ...}) and ``object``
(id -> {class_, location, size, parent_room, ...}). Coordinates are metres, z up; ``location`` is a
box centre and ``size`` its full extent, so a room is the box ``location +- size / 2`` and an object
is axis aligned (yaw 0). ``floor_number`` is a letter (``"A"`` = level 0) or a number.

Reading runs no code of the file: the pickle is read by a restricted unpickler that builds only
plain data (dicts, lists, tuples, sets, strings, bytes, numbers, numpy arrays, dtypes and scalars)
and refuses every other global with one error (``np.load(allow_pickle=True)`` would run whatever
the file asks for). Only a regular file of at most ``MAX_INPUT_BYTES`` is opened, an archive whose
members declare more than ``MAX_ARCHIVE_BYTES`` uncompressed (a zip bomb) is refused before inflating
it, and data whose shared (aliased) lists and object arrays expand to more than ``MAX_DATA_ITEMS``
items is refused before anything walks it.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.lib import format as npy_format

from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.files import check_input_file, expanded_items
from beliefscene.core.labels import map_label, map_room_type
from beliefscene.core.limits import MAX_ARCHIVE_BYTES, MAX_DATA_ITEMS, bounded_label
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph, Vec3
from beliefscene.io.common import adjacency_edges
from beliefscene.io.scene_json import validate_scene

try:  # numpy >= 2
    from numpy._core import multiarray as _multiarray
    from numpy._core import numeric as _numeric
except ImportError:  # numpy 1.x
    from numpy.core import multiarray as _multiarray  # type: ignore[no-redef]
    from numpy.core import numeric as _numeric  # type: ignore[no-redef]


class _Latin1Encode:
    """``_codecs.encode`` as protocol-2 pickles use it for ``bytes`` (``encode(text, "latin1")``), nothing else."""

    __slots__ = ()

    def __call__(self, text: object, encoding: object = "utf-8") -> bytes:
        if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
            raise pickle.UnpicklingError(f"_codecs.encode is allowed only for latin-1 text, not {encoding!r}")
        return text.encode("latin-1")


class _DType:
    """``numpy.dtype`` that always returns a new dtype (never a shared one a later BUILD could alter)."""

    __slots__ = ()

    def __call__(self, obj: Any, align: bool = False, copy: bool = False) -> np.dtype[Any]:
        return np.dtype(obj, bool(align), True)


def _allowed_globals() -> dict[tuple[str, str], Any]:
    """The globals a pickled 3DSG dict needs: numpy's array/dtype/scalar reconstruction and plain builtins."""
    numpy_parts: dict[str, Any] = {
        "multiarray._reconstruct": _multiarray._reconstruct,
        "multiarray.scalar": _multiarray.scalar,
        "numeric._frombuffer": vars(_numeric)["_frombuffer"],  # protocol-5 pickles of arrays
    }
    allowed: dict[tuple[str, str], Any] = {("numpy", "ndarray"): np.ndarray, ("numpy", "dtype"): _DType()}
    for core in ("numpy.core", "numpy._core"):
        for qualified, value in numpy_parts.items():
            module, name = qualified.split(".")
            allowed[(f"{core}.{module}", name)] = value
    for builtins in ("builtins", "__builtin__"):  # the second is how Python 2 pickles name them
        for kind in (set, frozenset, bytearray, complex):
            allowed[(builtins, kind.__name__)] = kind
    allowed[("_codecs", "encode")] = _Latin1Encode()
    return allowed


_ALLOWED_GLOBALS = _allowed_globals()


class _PlainDataUnpickler(pickle.Unpickler):
    """Unpickles plain data only: any global outside ``_ALLOWED_GLOBALS`` is refused before it is looked up."""

    def __init__(self, file: IO[bytes], path: Path):
        super().__init__(file, encoding="ASCII")  # np.load's default for Python 2 strings
        self.path = path

    def find_class(self, module: str, name: str) -> Any:
        try:
            return _ALLOWED_GLOBALS[(module, name)]
        except KeyError:
            raise BeliefSceneError(
                f"refused to load: the file asks to run '{module}.{name}' (only plain data is allowed)", self.path
            ) from None

    def persistent_load(self, pid: Any) -> Any:
        raise BeliefSceneError("refused to load: the pickle refers to a persistent object", self.path)


def _read_output(stream: IO[bytes], path: Path) -> Any:
    """The value of the ``output`` array (a .npy stream): its single item, unpickled as plain data."""
    version = npy_format.read_magic(stream)
    if version == (1, 0):
        _shape, _fortran, dtype = npy_format.read_array_header_1_0(stream)
    elif version in ((2, 0), (3, 0)):
        _shape, _fortran, dtype = npy_format.read_array_header_2_0(stream)
    else:
        raise BeliefSceneError(f"not a 3D Scene Graph .npz: 'output' has unknown .npy version {version}", path)
    if not dtype.hasobject:
        raise BeliefSceneError(f"not a 3D Scene Graph .npz: 'output' is a {dtype} array, not a pickled dict", path)
    value = _PlainDataUnpickler(stream, path).load()
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise BeliefSceneError(f"not a 3D Scene Graph .npz: 'output' holds {value.size} items, not one dict", path)
        value = value.item()
    return value


def _check_declared_sizes(archive: zipfile.ZipFile, path: Path) -> None:
    """Raise when the members of the archive declare more than ``MAX_ARCHIVE_BYTES`` uncompressed (a zip
    bomb), before any is inflated; zipfile stops every member at its declared size."""
    declared = sum(info.file_size for info in archive.infolist())
    if declared > MAX_ARCHIVE_BYTES:
        problem = (f"its members declare {declared / 1e9:.1f} GB uncompressed, more than the limit of "
                   f"{MAX_ARCHIVE_BYTES / 1e9:.2f} GB; not inflated")  # fmt: skip
        raise BeliefSceneError(problem, path)


def _children(node: Any) -> list[Any]:
    """The items directly inside plain data: dict keys and values, list, tuple and set items, the
    elements of an object array (``core.files.expanded_items``)."""
    if isinstance(node, dict):
        return [part for pair in node.items() for part in pair]
    if isinstance(node, list | tuple | set | frozenset):
        return list(node)
    if isinstance(node, np.ndarray) and node.dtype.hasobject:
        return list(node.ravel())
    return []


def _error_text(error: BaseException) -> str:
    return str(error) or type(error).__name__


def read_npz(path: str | Path) -> dict[str, Any]:
    """The scene-graph dict of a 3DSG ``.npz``, read without running code; BeliefSceneError when not one."""
    path = check_input_file(path, "Stanford 3D Scene Graph .npz")
    if not zipfile.is_zipfile(path):
        raise BeliefSceneError("not a Stanford 3D Scene Graph .npz file (not a zip archive)", path)
    try:
        with zipfile.ZipFile(path) as archive:
            _check_declared_sizes(archive, path)
            names = archive.namelist()
            member = next((name for name in ("output.npy", "output") if name in names), None)
            if member is None:
                arrays = [name.removesuffix(".npy") for name in names]
                raise BeliefSceneError(f"not a 3D Scene Graph .npz: no 'output' array (has {arrays})", path)
            with archive.open(member) as stream:
                data = _read_output(stream, path)
    except BeliefSceneError:
        raise
    except Exception as error:  # zip, .npy header or pickle damage: any exception the readers raise
        raise BeliefSceneError(f"not a Stanford 3D Scene Graph .npz file ({_error_text(error)})", path) from None
    if expanded_items(data, _children, MAX_DATA_ITEMS) > MAX_DATA_ITEMS:
        problem = (f"its object arrays and lists refer to each other, expanding to more than {MAX_DATA_ITEMS:_} "
                   "items (the limit); refused").replace("_", " ")  # fmt: skip
        raise BeliefSceneError(f"not a 3D Scene Graph .npz: {problem}", path)
    if not isinstance(data, dict) or not isinstance(data.get("room"), dict):
        raise BeliefSceneError("not a 3D Scene Graph .npz: 'output' is not a dict with a 'room' table", path)
    objects = data.get("object")
    if objects is not None and not isinstance(objects, dict):
        kind = type(objects).__name__
        raise BeliefSceneError(f"not a 3D Scene Graph .npz: 'object' is not a table of objects (type {kind})", path)
    for table in ("room", "object"):
        for key, record in (data.get(table) or {}).items():
            if not isinstance(record, dict):
                kind = type(record).__name__
                raise BeliefSceneError(f"not a 3D Scene Graph .npz: the record is not a dict (type {kind})", path,
                                       f"{table} {key}")  # fmt: skip
    return data


def _vec3(value: Any, what: str) -> Vec3:
    """Three floats from an array-like; ValueError naming ``what`` otherwise."""
    try:
        x, y, z = (float(v) for v in np.asarray(value, dtype=float).reshape(3))
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{what} is not three numbers: {value!r}") from None
    return (x, y, z)


def _level(floor: Any) -> int:
    """Level index of a 3DSG ``floor_number``: ``"A"`` -> 0, ``"B"`` -> 1, a number -> itself."""
    if isinstance(floor, str) and len(floor) == 1 and floor.isalpha():
        return ord(floor.upper()) - ord("A")
    try:
        return int(floor)
    except (TypeError, ValueError, OverflowError):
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
    raw = bounded_label(str(record.get("class_") or "").strip())
    if not raw:
        raise ValueError("object has no class_")
    position = _vec3(record.get("location"), "location")
    size = _vec3(record["size"], "size") if record.get("size") is not None else None
    return ObjectNode(f"o{record.get('id', key)}", map_label(raw) or raw, position, size, raw_label=raw)


def load_gibson(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Load one building of the Stanford 3D Scene Graph as a validated SceneGraph (``r<id>``, ``o<id>``)."""
    return scene_from_3dsg(read_npz(path), path, issues)


def scene_from_3dsg(data: dict[str, Any], path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """The validated SceneGraph of a 3DSG dict as ``read_npz`` returns it; ``path`` names it in messages."""
    path = Path(path)
    issues = issues if issues is not None else Issues()
    rooms: dict[Any, Room] = {}
    for key, record in data["room"].items():
        try:
            rooms[key] = _room(key, record)
        except ValueError as error:
            issues.report("bad room", str(error), path, f"room {key}")
    objects: dict[Any, list[ObjectNode]] = {key: [] for key in rooms}
    for key, record in (data.get("object") or {}).items():
        parent = record.get("parent_room")
        try:
            known = parent in rooms
        except TypeError:  # an unhashable id (a list, an array) is no room id
            raise BeliefSceneError(f"parent_room is not a room id: {parent!r}", path, f"object {key}") from None
        if not known:
            issues.report("object without room", f"parent_room {parent!r} is not a room of the file", path,
                          f"object {key}")  # fmt: skip
            continue
        try:
            objects[parent].append(_object(key, record))
        except ValueError as error:
            issues.report("bad object", str(error), path, f"object {key}")
    room_list = [Room(r.id, r.bounds, r.type, r.level, tuple(objects[k])) for k, r in rooms.items()]
    building = data.get("building")
    name = building.get("name") if isinstance(building, dict) else None
    if not isinstance(name, str | int | np.integer) or isinstance(name, bool) or not name:
        name = path.stem.removeprefix("3DSceneGraph_")
    meta: dict[str, object] = {"path": str(path)}
    scene = SceneGraph(str(name), tuple(room_list), source="gibson", edges=adjacency_edges(room_list), meta=meta)
    return validate_scene(scene, path, issues)
