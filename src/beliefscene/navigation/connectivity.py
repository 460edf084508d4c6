"""Room connectivity of a building: the doors, stairs and passages that lead from room to room.

``connectivity_for`` takes the best source there is:

1. a connectivity file, given or found beside the scene file by name: the Gibson ``building.yaml`` of
   "Optimal Scene Graph Planning" (``3DSceneGraph_<B>.npz`` -> ``<B>/building.yaml``) or the Matterport3D
   simulator's navigation graph (``<house>.house`` -> ``<house>_connectivity.json``);
2. what the scene carries: the room edges of a Spark-DSG (Hydra) scene, the doors of a procedural one;
3. else the rooms whose boxes touch, every shared wall taken for a door (``fallback=True``, one warning);

then the rooms that source leaves apart are joined, rule by rule (``join_components``, ``JOIN_RULES``: the
nearest viewpoints of a navigation graph, boxes within ``GAP_M``, a stairs room spanning two levels, the
nearest rooms of consecutive levels), each rule warned once; every portal records its ``source``.

Gibson maps: pixel ``(i, j)`` of a floor is the point ``grid_map_origin + (i + 0.5, j + 0.5) *
grid_map_resolution`` (x from i, y from j; the room grids reach 3 cm past the 3DSG room boxes on every
side). A door is the mean of the door cells the two rooms list for each other (either side listing
them is enough: Benevolence's utility room lists none of the cells its corridor lists), at the floor's
``ground_z``. Rooms of two floors are joined by stairs only: from the lower floor's ``up_stairs_portal``
(in its staircase room) to the upper floor's ``down_stairs_portal``, costing ``up_stairs_cost`` (the
3-D distance between the two points).

Matterport: an unobstructed line between included viewpoints of two rooms is a passage from one
viewpoint to the other (ends on the rooms' floors, cost the viewpoints' 3-D distance): per room pair the
shortest, and one more through another opening (``PASSAGES_PER_PAIR``). A viewpoint's
room is the region of its panorama (the house's ``P name index region 0 x y z`` lines); every viewpoint
must be a panorama of the house lying within ``MATCH_TOLERANCE_M`` of it.

Files are read as data only (YAML by a safe loader); a malformed or mismatching file is one
BeliefSceneError naming it. Rooms that no rule reaches are kept (the planner lists them as unreachable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.files import load_yaml, one_line, read_input_bytes, read_json
from beliefscene.core.scene import Room, SceneGraph, Vec3
from beliefscene.navigation.joining import join_components
from beliefscene.navigation.portals import (
    STAIRS_RISE_M,
    Connectivity,
    Portal,
    edge_portals,
    on_floor,
    procedural_portals,
    shared_point,
    touching_boxes,
)

__all__ = ["connectivity_file_beside", "connectivity_for", "read_connectivity", "read_panoramas"]

MATCH_TOLERANCE_M = 0.1
"""A file matches the scene when its room centres (Gibson) or viewpoints (Matterport) lie this close to the scene's."""
PASSAGES_PER_PAIR = 2
"""Most passages a navigation graph gives one pair of rooms (the shortest line, and one through another opening)."""
OPENING_APART_M = 2.0
"""Two passages of one room pair are two openings when their middles lie this far apart (wider than a door,
about the spacing of Matterport panoramas)."""

Array = NDArray[np.float64]


class _Malformed(ValueError):
    """A missing or mistyped field of a connectivity file; ``where`` names the record."""

    def __init__(self, message: str, where: str | None = None) -> None:
        super().__init__(message)
        self.where = where


# --- entry points ---------------------------------------------------------------------------------------------


def connectivity_for(
    scene: SceneGraph,
    path: str | Path | None = None,
    scene_path: str | Path | None = None,
    issues: Issues | None = None,
) -> Connectivity:
    """The room connectivity of ``scene``.

    From ``path`` (a Gibson ``building.yaml`` or a Matterport ``*_connectivity.json``, told apart by content),
    else from the file named after ``scene_path`` (default: the scene's ``meta["path"]``) when it exists, else
    from the scene itself (Spark-DSG room edges, procedural doors), else from touching room boxes (warns once).
    Skipped oddities of a file (a room the scene lacks) go to ``issues``.
    """
    issues = issues if issues is not None else Issues()
    meta_path = scene.meta.get("path")
    if scene_path is None and isinstance(meta_path, str):
        scene_path = meta_path
    if path is None:
        path = connectivity_file_beside(scene_path)
    if path is not None:
        given = read_connectivity(scene, path, scene_path, issues)
    elif scene.source == "procedural":
        given = Connectivity(procedural_portals(scene), "procedural", fallback=False)
    elif scene.source == "dsg" and scene.edges:
        given = Connectivity(edge_portals(scene, scene.edges, "passage", "dsg"), "dsg", fallback=False)
    else:
        given = touching_boxes(scene)
    return join_components(scene, given)


def connectivity_file_beside(scene_path: str | Path | None) -> Path | None:
    """The connectivity file named after a scene file, when it exists: ``.../3DSceneGraph_<B>.npz`` ->
    ``.../<B>/building.yaml``, ``.../<house>.house`` -> ``.../<house>_connectivity.json``."""
    if scene_path is None:
        return None
    scene_path = Path(scene_path)
    if scene_path.suffix == ".npz" and scene_path.stem.startswith("3DSceneGraph_"):
        found = scene_path.parent / scene_path.stem.removeprefix("3DSceneGraph_") / "building.yaml"
    elif scene_path.suffix == ".house":
        found = scene_path.with_name(f"{scene_path.stem}_connectivity.json")
    else:
        return None
    return found if found.is_file() else None


def read_connectivity(
    scene: SceneGraph, path: str | Path, scene_path: str | Path | None = None, issues: Issues | None = None
) -> Connectivity:
    """The portals of a connectivity file (Gibson ``building.yaml`` or Matterport JSON, sniffed) for ``scene``.

    A Matterport file needs the house file for its viewpoints' rooms: ``scene_path``, default the scene's
    ``meta["path"]``. Every malformed or mismatching file is one BeliefSceneError naming it.
    """
    path = Path(path)
    issues = issues if issues is not None else Issues()
    text = _read_text(path)
    try:
        if text.lstrip().startswith("["):
            viewpoints = _viewpoints(read_json(path, "Matterport connectivity"))
            house = _house_path(scene, scene_path, path)
            return _matterport(scene, viewpoints, read_panoramas(house, issues), path, house)
        floors, rooms = _gibson_map(load_yaml(text, path))
        _check_gibson_match(scene, rooms, path, issues)
        return Connectivity(_gibson_portals(scene, floors, rooms, path, issues), "gibson-map", fallback=False)
    except _Malformed as error:
        raise BeliefSceneError(one_line(str(error)), path, error.where) from None


# --- reading ---------------------------------------------------------------------------------------------------


def _read_text(path: Path) -> str:
    """The UTF-8 text of a file; one BeliefSceneError when it is missing, a folder, a device or FIFO, too
    large (``MAX_INPUT_BYTES``) or binary."""
    raw = read_input_bytes(path, "connectivity")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise BeliefSceneError("not UTF-8 text, expected a building.yaml or a connectivity .json", path) from None


def _field(record: Any, key: str, where: str) -> Any:
    if not isinstance(record, dict):
        raise _Malformed(f"expected a table, found {type(record).__name__}", where)
    if key not in record:
        raise _Malformed(f"'{key}' is missing", where)
    return record[key]


def _table(record: Any, key: str, where: str) -> dict[Any, Any]:
    value = _field(record, key, where)
    if not isinstance(value, dict):
        raise _Malformed(f"'{key}' is not a table (found {type(value).__name__})", where)
    return value


def _numbers(value: Any, shape: tuple[int, ...], what: str, where: str) -> Array:
    """``value`` as finite float64 numbers of ``shape`` (-1: any length)."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise _Malformed(f"{what} is not numbers: {one_line(repr(value), 60)}", where) from None
    fits = array.ndim == len(shape) and all(s in (-1, n) for s, n in zip(shape, array.shape, strict=True))
    if not fits or array.size == 0 or not np.isfinite(array).all():
        wanted = " x ".join("n" if s < 0 else str(s) for s in shape)
        raise _Malformed(f"{what} is not {wanted} finite numbers: {one_line(repr(value), 60)}", where)
    return array


def _room_id(value: Any, where: str) -> str:
    """``r<id>``, as ``load_gibson`` names the 3DSG rooms."""
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise _Malformed(f"room id {one_line(repr(value), 40)} is neither a number nor text", where)
    return f"r{value}"


# --- Gibson maps -----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Stairs:
    room: str  # the staircase room
    point: Array  # [2] metres
    cost: float  # metres of the flight (inf: closed)


@dataclass(frozen=True)
class _Floor:
    ground_z: float
    rooms: tuple[str, ...]
    up: _Stairs | None
    down: _Stairs | None


@dataclass(frozen=True)
class _MapRoom:
    id: str
    floor: int  # index into the floors
    location: Array | None  # [2] metres: the room's centre
    linked: frozenset[str]  # rooms it lists, by connection or door cells
    doors: dict[str, Array]  # other room -> [k, 2] door cells, metres


def _stairs(record: dict[Any, Any], way: str, metres: Any, where: str) -> _Stairs | None:
    """The ``up``/``down`` stairs of a floor record, None when it has none."""
    portal, stair = record.get(f"{way}_stairs_portal"), record.get(f"{way}_stairs_id", -1)
    if portal is None or stair in (-1, None):
        return None
    point = metres(_numbers(portal, (2,), f"{way}_stairs_portal", where))
    cost = record.get(f"{way}_stairs_cost", math.inf)
    if isinstance(cost, bool) or not isinstance(cost, int | float) or math.isnan(cost) or cost < 0:
        raise _Malformed(f"{way}_stairs_cost is not a number of metres: {one_line(repr(cost), 40)}", where)
    return _Stairs(_room_id(stair, where), point, float(cost))


def _map_room(key: Any, record: Any, floor: int, metres: Any, where: str) -> _MapRoom:
    if not isinstance(record, dict):
        raise _Malformed(f"expected a table, found {type(record).__name__}", where)
    room_id = _room_id(record.get("id", key), where)
    cells, connected = record.get("door_grids") or {}, record.get("connected_room_ids") or []
    if not isinstance(cells, dict) or not isinstance(connected, list):
        raise _Malformed("'door_grids' is not a table or 'connected_room_ids' not a list", where)
    doors = {_room_id(k, where): metres(_numbers(v, (-1, 2), f"door cells to {k}", where)) for k, v in cells.items()}
    location = record.get("location")
    centre = None if location is None else _numbers(location, (3,), "location", where)[:2]
    return _MapRoom(room_id, floor, centre, frozenset(_room_id(k, where) for k in connected) | set(doors), doors)


def _gibson_map(data: Any) -> tuple[list[_Floor], dict[str, _MapRoom]]:
    """The floors and rooms of a ``building.yaml``."""
    if not isinstance(data, dict) or "floors" not in data:
        raise _Malformed("neither a Gibson building.yaml (no 'floors') nor a Matterport connectivity file (a list)")
    floors: list[_Floor] = []
    rooms: dict[str, _MapRoom] = {}
    for key, record in _table(data, "floors", "the building").items():
        where = f"floor {key}"
        origin = _numbers(_field(record, "grid_map_origin", where), (2,), "grid_map_origin", where)
        resolution = _numbers(_field(record, "grid_map_resolution", where), (2,), "grid_map_resolution", where)
        ground_z = _numbers(_field(record, "ground_z", where), (), "ground_z", where)
        if (resolution <= 0).any():
            raise _Malformed("grid_map_resolution is not positive", where)

        def metres(cells: Array, origin: Array = origin, resolution: Array = resolution) -> Array:
            return origin + (cells + 0.5) * resolution  # [..., 2] pixel (i, j) -> (x, y) at the cell centre

        table = _table(record, "rooms", where)
        floor_rooms = [_map_room(k, r, len(floors), metres, f"{where}, room {k}") for k, r in table.items()]
        rooms.update((room.id, room) for room in floor_rooms)
        up, down = _stairs(record, "up", metres, where), _stairs(record, "down", metres, where)
        floors.append(_Floor(float(ground_z), tuple(room.id for room in floor_rooms), up, down))
    return floors, rooms


def _check_gibson_match(scene: SceneGraph, rooms: dict[str, _MapRoom], path: Path, issues: Issues) -> None:
    """Raise when the map is of another building (no room in common, or a room centre far from the scene's box)."""
    boxes = {room.id: room.bounds for room in scene.rooms}
    common = [room for room in rooms.values() if room.id in boxes]
    if not common:
        raise BeliefSceneError(f"does not match scene {scene.id}: it has none of the file's rooms", path)
    for room in common:
        box = boxes[room.id]
        if room.location is None:
            continue
        off = math.dist(room.location, ((box.min[0] + box.max[0]) / 2, (box.min[1] + box.max[1]) / 2))
        if off > MATCH_TOLERANCE_M:
            problem = f"room {room.id} lies {off:.2f} m from the scene's (more than {MATCH_TOLERANCE_M} m)"
            raise BeliefSceneError(f"does not match scene {scene.id}: {problem}", path)
    missing = sorted({*rooms, *(k for room in rooms.values() for k in room.linked)} - set(boxes))
    if len(missing) == 1:
        issues.report("room not in scene", f"room {missing[0]} is not in scene {scene.id}; its doors are skipped", path)
    elif missing:  # one line for them all (a map of 200 000 foreign rooms is one warning)
        first = ", ".join(missing[:5]) + (", ..." if len(missing) > 5 else "")
        problem = f"{len(missing)} rooms are not in scene {scene.id} ({first}); their doors are skipped"
        issues.report("room not in scene", problem, path)


def _gibson_stairs(scene: SceneGraph, floors: list[_Floor], rooms: dict[str, _MapRoom]) -> list[Portal]:
    """A stairs portal from each floor's up stairs to the room at their top on the floor whose down stairs they are."""
    boxes = {room.id: room.bounds for room in scene.rooms}
    portals = []
    for floor in floors:
        up = floor.up
        if up is None or up.room not in boxes or math.isinf(up.cost):
            continue
        upper, down = next(((f, f.down) for f in floors if f.down is not None and f.down.room == up.room), (None, None))
        if upper is None or down is None:
            continue
        bottom = (float(up.point[0]), float(up.point[1]), floor.ground_z)
        top = (float(down.point[0]), float(down.point[1]), upper.ground_z)
        stair_links = rooms[up.room].linked if up.room in rooms else frozenset()
        linked = [r for r in upper.rooms if up.room in rooms[r].linked or r in stair_links]
        holding = [r for r in upper.rooms if r in boxes and boxes[r].contains_xy(top[0], top[1])]
        for room_id in linked or holding:
            if room_id in boxes and room_id != up.room:
                portals.append(Portal((up.room, room_id), (bottom, top), "stairs", up.cost, "gibson-map"))
    return portals


def _gibson_portals(
    scene: SceneGraph, floors: list[_Floor], rooms: dict[str, _MapRoom], path: Path, issues: Issues
) -> tuple[Portal, ...]:
    """Doors between rooms of a floor (either side's listing counts), then the stairs between floors."""
    scene_rooms = {room.id: room for room in scene.rooms}
    stairs = _gibson_stairs(scene, floors, rooms)
    climbed = {frozenset(p.rooms) for p in stairs}
    pairs = {frozenset((room.id, other)): (room.id, other) for room in rooms.values() for other in sorted(room.linked)}
    doors = []
    for key, (a, b) in pairs.items():
        if a not in scene_rooms or b not in scene_rooms or b not in rooms:
            continue
        if rooms[a].floor != rooms[b].floor:
            if key not in climbed:
                problem = f"rooms {a} and {b} are on different floors and no stairs join them; skipped"
                issues.report("connection across floors", problem, path)
            continue
        cells = [rooms[x].doors[y] for x, y in ((a, b), (b, a)) if y in rooms[x].doors]
        xy = np.concatenate(cells).mean(axis=0) if cells else shared_point(scene_rooms[a].bounds, scene_rooms[b].bounds)
        end = (float(xy[0]), float(xy[1]), floors[rooms[a].floor].ground_z)
        doors.append(Portal((a, b), (end, end), "door", source="gibson-map"))
    return (*doors, *stairs)


# --- Matterport navigation graphs ------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Viewpoint:
    name: str
    position: Array  # [3] metres
    included: bool
    unobstructed: tuple[bool, ...]


def _viewpoints(data: Any) -> list[_Viewpoint]:
    """The viewpoints of a Matterport connectivity file (``pose`` row-major 4 x 4: the translation is the position)."""
    if not isinstance(data, list) or not data:
        raise _Malformed("not a Matterport connectivity file: expected a list of viewpoints")
    viewpoints = []
    for k, record in enumerate(data):
        where = f"viewpoint {k}"
        name, included = _field(record, "image_id", where), _field(record, "included", where)
        unobstructed = _field(record, "unobstructed", where)
        pose = _numbers(_field(record, "pose", where), (16,), "pose", where)
        if not isinstance(name, str) or not isinstance(included, bool):
            raise _Malformed("'image_id' is not text or 'included' not true/false", where)
        if not isinstance(unobstructed, list) or len(unobstructed) != len(data):
            raise _Malformed(f"'unobstructed' is not a list of {len(data)} (one per viewpoint)", where)
        viewpoints.append(_Viewpoint(name, pose[[3, 7, 11]], included, tuple(bool(u) for u in unobstructed)))
    return viewpoints


def _house_path(scene: SceneGraph, scene_path: str | Path | None, path: Path) -> Path:
    house = scene_path if scene_path is not None else scene.meta.get("path")
    if not isinstance(house, str | Path) or Path(house).suffix != ".house":
        problem = "a Matterport connectivity file needs the scene's .house file (scene_path): its viewpoints' rooms"
        raise BeliefSceneError(problem, path)
    return Path(house)


def read_panoramas(house: str | Path, issues: Issues | None = None) -> dict[str, tuple[int, Vec3]]:
    """Panorama name -> (region index, position in metres) from the ``P name index region 0 x y z`` lines of a
    ``.house`` file; malformed lines are reported to ``issues`` and skipped."""
    house = Path(house)
    issues = issues if issues is not None else Issues()
    lines = read_input_bytes(house, "Matterport .house").decode("utf-8", errors="replace").splitlines()
    panoramas: dict[str, tuple[int, Vec3]] = {}
    for number, line in enumerate(lines, start=1):
        tokens = line.split()
        if not tokens or tokens[0] != "P":
            continue
        try:
            x, y, z = (float(t) for t in tokens[5:8])
            panoramas[tokens[1]] = (int(tokens[3]), (x, y, z))
        except (ValueError, IndexError):
            issues.report("malformed line", "P line is not 'P name index region 0 x y z'", house, f"line {number}")
    return panoramas


def _matterport(
    scene: SceneGraph, viewpoints: list[_Viewpoint], panoramas: dict[str, tuple[int, Vec3]], path: Path, house: Path
) -> Connectivity:
    """The passages of a navigation graph (``_passages``) and its included viewpoints with their rooms."""
    unknown = [v.name for v in viewpoints if v.name not in panoramas]
    if unknown:
        problem = f"{len(unknown)} of its {len(viewpoints)} viewpoints are no panorama of the house"
        raise BeliefSceneError(f"does not match {house.name}: {problem} (first: {unknown[0]})", path)
    for v in viewpoints:
        off = math.dist(v.position, panoramas[v.name][1])
        if off > MATCH_TOLERANCE_M:
            problem = f"viewpoint {v.name} lies {off:.2f} m from its panorama (more than {MATCH_TOLERANCE_M} m)"
            raise BeliefSceneError(f"does not match {house.name}: {problem}", path)
    by_id = {room.id: room for room in scene.rooms}
    rooms = [by_id.get(f"r{panoramas[v.name][0]}") if v.included else None for v in viewpoints]  # None: left out
    if not any(rooms):
        raise BeliefSceneError(f"does not match scene {scene.id}: no viewpoint lies in one of its rooms", path)
    kept = [(room.id, _vec(v.position)) for v, room in zip(viewpoints, rooms, strict=True) if room is not None]
    return Connectivity(_passages(viewpoints, rooms), "mp3d-navigation", fallback=False, viewpoints=tuple(kept))


def _vec(point: Array) -> Vec3:
    return (float(point[0]), float(point[1]), float(point[2]))


def _passages(viewpoints: list[_Viewpoint], rooms: list[Room | None]) -> tuple[Portal, ...]:
    """Per pair of rooms, the shortest unobstructed line between included viewpoints of the two, and a second
    one where the rooms share another opening (its middle at least ``OPENING_APART_M`` from the first's):
    ``PASSAGES_PER_PAIR`` at most, so the portals grow with the rooms, not with the viewpoints' pairs."""
    index = {room.id: k for k, room in enumerate(r for r in dict.fromkeys(rooms) if r is not None)}
    by_index = {k: room for room in rooms if room is not None for k in [index[room.id]]}
    label = np.array([-1 if room is None else index[room.id] for room in rooms], np.intp)  # [V]
    open_ = np.array([v.unobstructed for v in viewpoints], bool)  # [V, V]
    i, j = np.nonzero(np.triu(open_ | open_.T, 1) & (label[:, None] >= 0) & (label[None, :] >= 0))
    i, j = i[label[i] != label[j]], j[label[i] != label[j]]
    if len(i) == 0:
        return ()
    xyz = np.array([v.position for v in viewpoints], np.float64)  # [V, 3]
    length = np.linalg.norm(xyz[i] - xyz[j], axis=1)
    low, high = np.minimum(label[i], label[j]), np.maximum(label[i], label[j])
    order = np.lexsort((length, high, low))  # by room pair, then shortest first
    i, j, length, key = i[order], j[order], length[order], low[order] * len(index) + high[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    middle = (xyz[i] + xyz[j]) / 2
    portals = []
    for lo, hi in zip(starts, [*starts[1:], len(key)], strict=True):
        picked = [lo]
        apart = np.flatnonzero(np.linalg.norm(middle[lo:hi, :2] - middle[lo, :2], axis=1) >= OPENING_APART_M)
        if PASSAGES_PER_PAIR > 1 and len(apart):
            picked.append(lo + int(apart[0]))
        for k in picked:
            a, b = by_index[int(label[i[k]])], by_index[int(label[j[k]])]
            u, v = xyz[i[k]], xyz[j[k]]
            kind = "stairs" if abs(u[2] - v[2]) > STAIRS_RISE_M else "passage"
            ends = (on_floor(u, a), on_floor(v, b))
            portals.append(Portal((a.id, b.id), ends, kind, float(length[k]), "mp3d-navigation"))
    return tuple(portals)
