"""Room connectivity: tiny Gibson maps and Matterport graphs written in the test (well formed, broken,
mismatching), the scene's own doors and the touching-boxes fallback, and the real files when present."""

from __future__ import annotations

import json
import math
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.core.scene import Bounds, Room, SceneGraph
from beliefscene.io.mp3d import load_house
from beliefscene.io.registry import load_any
from beliefscene.navigation.connectivity import connectivity_file_beside, connectivity_for, read_panoramas
from beliefscene.navigation.joining import GAP_M, JOIN_RULES, join_components
from beliefscene.navigation.portals import STAIRS_M_PER_RISE, Connectivity, Portal
from beliefscene.procedural import generate_building

from .conftest import SHARED_DATA, box

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"

# --- a tiny Gibson map of the ``tiny`` building: pixel (i, j) is the point (i / 100, j / 100) ------------------


def _floor(ground_z: float, rooms: dict[int, Any], **stairs: Any) -> dict[str, Any]:
    return {"grid_map_origin": [-0.005, -0.005], "grid_map_resolution": [0.01, 0.01], "ground_z": ground_z,
            "rooms": rooms, **stairs}  # fmt: skip


def _map_room(rid: int, x: float, y: float, doors: dict[int, list[list[int]]], connected: list[int]) -> dict[str, Any]:
    return {"id": rid, "location": [x, y, 1.25], "connected_room_ids": connected, "door_grids": doors}


def tiny_map() -> dict[str, Any]:
    """Doors r1-r2 at (4, 1) (both list cells), r2-r3 at (8, 3) (only r2 lists it), r1-r5 at (0.5, 3); stairs from
    (0.5, 3.5) in r5 up to (3.5, 3.5) in r4 costing 4 m; r6 has no door."""
    ground = {
        1: _map_room(1, 2, 2, {2: [[400, 90], [400, 110]], 5: [[50, 300]]}, [2, 5]),
        2: _map_room(2, 6, 2, {1: [[400, 100]], 3: [[800, 300]]}, [1, 3]),
        3: _map_room(3, 10, 2, {}, []),
        5: _map_room(5, 0.5, 3.5, {1: [[50, 300]], 4: [[350, 350]]}, [1, 4]),
        6: _map_room(6, 21, 1, {}, []),
    }
    upper = {4: _map_room(4, 2, 2, {5: [[350, 350]]}, [5])}
    return {"name": "tiny", "floors": {
        0: _floor(0.0, ground, up_stairs_id=5, up_stairs_portal=[50, 350], up_stairs_cost=4.0,
                  down_stairs_id=-1, down_stairs_portal=None, down_stairs_cost=math.inf),
        1: _floor(3.0, upper, down_stairs_id=5, down_stairs_portal=[350, 350], down_stairs_cost=4.0,
                  up_stairs_id=-1, up_stairs_portal=None, up_stairs_cost=math.inf),
    }}  # fmt: skip


def write_yaml(path: Path, data: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def by_rooms(connectivity: Connectivity) -> dict[frozenset[str], Portal]:
    return {frozenset(p.rooms): p for p in connectivity.portals}


def test_tiny_gibson_map_gives_doors_at_the_mean_of_their_cells_and_the_stairs(tiny: SceneGraph, tmp_path: Path):
    c = connectivity_for(tiny, write_yaml(tmp_path / "building.yaml", tiny_map()))
    assert (c.source, c.fallback) == ("gibson-map", False)
    portals = by_rooms(c)
    assert set(portals) == {frozenset(p) for p in (("r1", "r2"), ("r2", "r3"), ("r1", "r5"), ("r5", "r4"))}
    for pair, xy in ((("r1", "r2"), (4.0, 1.0)), (("r2", "r3"), (8.0, 3.0)), (("r1", "r5"), (0.5, 3.0))):
        door = portals[frozenset(pair)]
        assert (door.kind, door.cost) == ("door", 0.0)
        assert door.ends[0] == door.ends[1] == pytest.approx((*xy, 0.0))
    stairs = portals[frozenset(("r5", "r4"))]
    assert (stairs.rooms, stairs.kind, stairs.cost) == (("r5", "r4"), "stairs", 4.0)
    assert stairs.ends[0] == pytest.approx((0.5, 3.5, 0.0)) and stairs.ends[1] == pytest.approx((3.5, 3.5, 3.0))


def test_a_door_listed_by_one_side_only_is_taken(tiny: SceneGraph, tmp_path: Path):
    data = tiny_map()
    assert data["floors"][0]["rooms"][3]["door_grids"] == {}  # r3 lists nothing, r2 lists r3
    assert frozenset(("r2", "r3")) in by_rooms(connectivity_for(tiny, write_yaml(tmp_path / "b.yaml", data)))


def test_the_map_is_found_beside_the_3dsg_file_by_name(tiny: SceneGraph, tmp_path: Path):
    npz = tmp_path / "3DSceneGraph_Tiny.npz"
    found = write_yaml(tmp_path / "Tiny" / "building.yaml", tiny_map())
    assert connectivity_file_beside(npz) == found
    assert connectivity_for(tiny, scene_path=npz).source == "gibson-map"
    assert connectivity_for(replace(tiny, meta={"path": str(npz)})).source == "gibson-map"
    assert connectivity_file_beside(tmp_path / "3DSceneGraph_Other.npz") is None


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("floors: {0: [unclosed\n", "not valid YAML"),
        ("floors: !!python/object/apply:os.system ['echo ran > ran.txt']\n", "not valid YAML"),
        ("floors: 3\n", "'floors' is not a table"),
        ("name: x\n", "neither a Gibson building.yaml"),
        ("- 1\n- 2\n", "neither a Gibson building.yaml"),
        ("\xff\xfe", "not UTF-8"),
    ],
)
def test_a_broken_yaml_is_one_error_naming_the_file(tiny: SceneGraph, tmp_path: Path, text: str, message: str):
    path = tmp_path / "building.yaml"
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(BeliefSceneError, match=message) as raised:
        connectivity_for(tiny, path)
    assert str(path) in str(raised.value) and "\n" not in str(raised.value)
    assert not (tmp_path / "ran.txt").exists()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["floors"][0]["rooms"][1]["door_grids"].update({2: [[1, "a"]]}), r"\(floor 0, room 1\): door"),
        (lambda d: d["floors"][0].update(grid_map_resolution=[0.01, 0]), "grid_map_resolution is not positive"),
        (lambda d: d["floors"][1].pop("ground_z"), r"\(floor 1\): 'ground_z' is missing"),
        (lambda d: d["floors"][0].update(up_stairs_cost="far"), "up_stairs_cost is not a number"),
        (lambda d: d["floors"][0]["rooms"].update({7: [1, 2]}), r"\(floor 0, room 7\): expected a table"),
        (lambda d: d["floors"][0]["rooms"][2].update(location=[60, 2, 1]), "does not match scene tiny: room r2"),
        (lambda d: d.update(floors={0: _floor(0.0, {9: _map_room(9, 0, 0, {}, [])})}), "none of the file's rooms"),
    ],
)
def test_a_malformed_or_mismatching_map_is_one_error(tiny: SceneGraph, tmp_path: Path, edit: Any, message: str):
    data = tiny_map()
    edit(data)
    with pytest.raises(BeliefSceneError, match=message):
        connectivity_for(tiny, write_yaml(tmp_path / "building.yaml", data))


def test_map_rooms_the_scene_lacks_are_reported_and_skipped(tiny: SceneGraph, tmp_path: Path):
    scene = replace(tiny, rooms=tuple(r for r in tiny.rooms if r.id != "r3"))
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match="room r3 is not in scene tiny"):
        c = connectivity_for(scene, write_yaml(tmp_path / "building.yaml", tiny_map()), issues=issues)
    assert issues.counts == Counter({"room not in scene": 1})
    assert frozenset(("r2", "r3")) not in by_rooms(c) and len(c.portals) == 3


# --- a tiny Matterport house with three panoramas --------------------------------------------------------------


def _house(tmp_path: Path, panoramas: list[tuple[str, int, tuple[float, float, float]]]) -> Path:
    lines = [f"P {name} {k} {region} 0 {x} {y} {z} 0 0 0 0 0" for k, (name, region, (x, y, z)) in enumerate(panoramas)]
    path = tmp_path / "tiny.house"
    path.write_text((FIXTURES / "tiny.house").read_text() + "\n".join(lines) + "\n")
    return path


def _load(house: Path) -> SceneGraph:
    """The house's scene (the fixture's deliberately bad objects are skipped quietly)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeliefSceneWarning)
        return load_house(house)


def _viewpoint(name: str, xyz: tuple[float, float, float], included: bool, unobstructed: list[bool]) -> dict[str, Any]:
    pose = [1, 0, 0, xyz[0], 0, 1, 0, xyz[1], 0, 0, 1, xyz[2], 0, 0, 0, 1]
    return {"image_id": name, "pose": pose, "included": included, "unobstructed": unobstructed, "height": 1.5}


PANORAMAS = [("p0", 0, (2.0, 2.0, 1.5)), ("p1", 1, (6.0, 2.0, 1.5)), ("p2", 2, (1.5, 5.0, 1.5))]


def _graph(tmp_path: Path, shift: float = 0.0, name: str = "p1") -> Path:
    """p0 - p1 unobstructed, p0 - p2 too but p2 is excluded; p1 - p2 obstructed."""
    viewpoints = [
        _viewpoint("p0", (2.0, 2.0, 1.5), True, [False, True, True]),
        _viewpoint(name, (6.0 + shift, 2.0, 1.5), True, [True, False, False]),
        _viewpoint("p2", (1.5, 5.0, 1.5), False, [True, False, False]),
    ]
    path = tmp_path / "tiny_connectivity.json"
    path.write_text(json.dumps(viewpoints))
    return path


def test_tiny_matterport_graph_gives_passages_between_viewpoints_of_two_rooms(tmp_path: Path):
    house = _house(tmp_path, PANORAMAS)
    scene = _load(house)
    assert read_panoramas(house) == {name: (region, xyz) for name, region, xyz in PANORAMAS}
    graph = _graph(tmp_path)
    assert connectivity_file_beside(house) == graph
    with pytest.warns(BeliefSceneWarning, match="1 portal guessed, rooms holding no viewpoint .* r2-r0"):
        c = connectivity_for(scene)
    assert (c.source, c.fallback, c.rules) == ("mp3d-navigation", False, ("nearest-viewpoint",))
    passage = Portal(("r0", "r1"), ((2.0, 2.0, 0.0), (6.0, 2.0, 0.0)), "passage", 4.0, "mp3d-navigation")
    r2 = scene.room("r2").bounds  # its one viewpoint is excluded: it joins the nearest included one, p0 of r0
    entry = (min(max(2.0, r2.min[0]), r2.max[0]), min(max(2.0, r2.min[1]), r2.max[1]), r2.min[2])
    assert c.portals[0] == passage and len(c.portals) == 2
    guessed = c.portals[1]
    assert (guessed.rooms, guessed.source) == (("r2", "r0"), "nearest-viewpoint")
    assert guessed.ends == (entry, (2.0, 2.0, 0.0))
    assert guessed.cost == pytest.approx(math.dist(entry[:2], (2.0, 2.0)))


@pytest.mark.parametrize(
    ("shift", "name", "message"),
    [(0.5, "p1", "viewpoint p1 lies 0.50 m from its panorama"), (0.0, "q9", "1 of its 3 viewpoints are no panorama")],
)
def test_a_mismatching_matterport_graph_is_one_error(tmp_path: Path, shift: float, name: str, message: str):
    house = _house(tmp_path, PANORAMAS)
    with pytest.raises(BeliefSceneError, match=f"does not match tiny.house: {message}") as raised:
        connectivity_for(_load(house), _graph(tmp_path, shift, name))
    assert str(tmp_path / "tiny_connectivity.json") in str(raised.value)


def test_a_matterport_graph_needs_the_house(tiny: SceneGraph, tmp_path: Path):
    with pytest.raises(BeliefSceneError, match=r"needs the scene's \.house file"):
        connectivity_for(tiny, _graph(tmp_path))


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ("[1, 2", "not valid JSON"),
        ("[]", "not a Matterport connectivity file"),
        ('[{"image_id": "p0", "pose": [1, 2], "included": true, "unobstructed": [false]}]', "pose is not 16"),
        ('[{"image_id": "p0", "included": true}]', r"\(viewpoint 0\): 'unobstructed' is missing"),
    ],
)
def test_a_malformed_matterport_graph_is_one_error(tmp_path: Path, data: str, message: str):
    house = _house(tmp_path, PANORAMAS)
    path = tmp_path / "graph.json"
    path.write_text(data)
    with pytest.raises(BeliefSceneError, match=message):
        connectivity_for(_load(house), path)


# --- the scene's own doors, and the fallback -------------------------------------------------------------------


def test_touching_boxes_fallback_warns_once_and_puts_doors_mid_wall(tiny: SceneGraph):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = connectivity_for(tiny)
    assert [str(w.message) for w in caught if w.category is BeliefSceneWarning] == [
        "scene tiny: no connectivity file and no known doors; 3 doors guessed from touching room boxes "
        "(every shared wall becomes a door)",
        "scene tiny: 1 portal guessed, levels joined through a stairs room spanning them: r5-r4",
    ]  # r6 lies 8 m from every room (more than GAP_M): it stays apart
    assert (c.source, c.fallback, c.rules) == ("touching-boxes", True, ("stairs-room",))
    portals = by_rooms(c)
    assert set(portals) == {frozenset(p) for p in (("r1", "r2"), ("r2", "r3"), ("r1", "r5"), ("r5", "r4"))}
    assert portals[frozenset(("r1", "r2"))].ends == ((4.0, 2.0, 0.0), (4.0, 2.0, 0.0))
    assert portals[frozenset(("r1", "r5"))].ends[0] == (0.5, 3.5, 0.0)  # r5 lies inside r1: the middle of r5
    assert {p.kind for p in c.portals if p.source == "touching-boxes"} == {"touching"}
    stairs = portals[frozenset(("r5", "r4"))]  # r5's box (0 to 5.5 m) reaches above r4's floor (3 m)
    assert (stairs.kind, stairs.source, stairs.ends) == ("stairs", "stairs-room", ((0.5, 3.5, 0.0), (0.5, 3.5, 3.0)))
    assert stairs.cost == pytest.approx(STAIRS_M_PER_RISE * 3.0)


def test_scene_edges_between_levels_become_stairs(tiny: SceneGraph):
    scene = replace(tiny, edges=(("r1", "r4"),))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        portal, *guessed = connectivity_for(scene).portals
    assert ["1 doors guessed" in str(w.message) for w in caught] == [True, False]  # then the joining rule's
    assert {p.source for p in guessed} == {"nearby-boxes"}  # r2, r3 and r5 touch r1's component
    assert (portal.rooms, portal.ends, portal.kind) == (("r1", "r4"), ((2.0, 2.0, 0.0), (2.0, 2.0, 3.0)), "stairs")
    assert portal.cost == pytest.approx(1.7 * 3.0)


def test_dsg_room_edges_are_passages_without_a_warning(tiny: SceneGraph):
    scene = replace(tiny, source="dsg", edges=(("r2", "r3"),))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = connectivity_for(replace(scene, rooms=scene.rooms[1:3]))
    assert c == Connectivity((Portal(("r2", "r3"), ((8.0, 2.0, 0.0), (8.0, 2.0, 0.0)), "passage", 0.0, "dsg"),), "dsg",
                             False)  # fmt: skip


@pytest.mark.parametrize("seed", range(6))
def test_procedural_doors_are_the_generator_door_objects(seed: int):
    scene = generate_building(seed)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = connectivity_for(scene)
    given = [p for p in c.portals if p.source == "procedural"]
    assert (c.source, c.fallback, len(given)) == ("procedural", False, len(scene.edges))
    assert all("guessed, rooms joined where their boxes touch" in str(w.message) for w in caught)  # doorless rooms
    assert len(caught) == len(c.rules) <= 1 and (len(c.portals) > len(given)) == bool(c.rules)
    rooms = {room.id: room for room in scene.rooms}
    doors = [o.position[:2] for room in scene.rooms for o in room.objects if o.label == "door"]
    for portal in given:
        a, b = (rooms[r] for r in portal.rooms)
        if portal.kind == "stairs":
            assert a.level != b.level and portal.cost > 3.0
            continue
        x, y, _ = portal.ends[0]
        assert a.bounds.contains_xy(x, y, 1e-6) and b.bounds.contains_xy(x, y, 1e-6)
        near = min(math.dist((x, y), d) for d in doors)
        assert (near < 0.05) == (portal.kind == "door")  # a door object 2.5 cm inside the wall, or an open passage


# --- the real data ---------------------------------------------------------------------------------------------

GIBSON_COUNTS = {"Allensville": (11, 0), "Benevolence": (14, 2), "Collierville": (14, 2)}
"""(doors, stairs): Benevolence's 14 doors are the 13 pairs its rooms list as connected plus the corridor's door
cells to the utility room, which lists no connection."""


def _within(bounds: Bounds, xy: tuple[float, float]) -> float:
    """How far (m) ``xy`` lies outside the XY box (0 inside)."""
    return max(bounds.min[0] - xy[0], xy[0] - bounds.max[0], bounds.min[1] - xy[1], xy[1] - bounds.max[1], 0.0)


@pytest.mark.parametrize("building", GIBSON_COUNTS)
def test_real_gibson_maps(gibson_scene: Callable[[str], SceneGraph], building: str):
    scene = gibson_scene(building)
    c = connectivity_for(scene)  # found beside the .npz by name
    assert (c.source, c.fallback) == ("gibson-map", False)
    kinds = Counter(p.kind for p in c.portals)
    assert (kinds["door"], kinds["stairs"]) == GIBSON_COUNTS[building] and sum(kinds.values()) == len(c.portals)
    rooms = {room.id: room for room in scene.rooms}
    for portal in c.portals:
        for room, end in zip(portal.rooms, portal.ends, strict=True):
            assert _within(rooms[room].bounds, end[:2]) <= 0.3, (portal, room)
            assert abs(end[2] - rooms[room].bounds.min[2]) < 0.15  # on the room's floor
        if portal.kind == "door":
            a, b = (rooms[r] for r in portal.rooms)
            assert a.level == b.level and portal.cost == 0.0
            assert _within(a.bounds, portal.ends[0][:2]) <= 0.05 and _within(b.bounds, portal.ends[0][:2]) <= 0.05
        else:
            assert 4.1 < portal.cost < 4.7
            assert portal.cost == pytest.approx(math.dist(*portal.ends), abs=0.02)  # the 3-D length of the flight
    if building == "Benevolence":
        assert frozenset(("r8", "r16")) in by_rooms(c)


def test_real_matterport_graph(mp3d_data: Path):
    house = mp3d_data / "17DRP5sb8fy.house"
    scene = _load(house)
    c = connectivity_for(scene)
    pairs = {frozenset(p.rooms) for p in c.portals}  # 36 unobstructed lines over 14 room pairs: one per pair
    assert (c.source, c.fallback, c.rules, len(c.portals), len(pairs)) == ("mp3d-navigation", False, (), 14, 14)
    panoramas = read_panoramas(house)
    graph = json.loads((mp3d_data / "17DRP5sb8fy_connectivity.json").read_text())
    offsets = [math.dist(np.array(v["pose"])[[3, 7, 11]], panoramas[v["image_id"]][1]) for v in graph]
    assert len(graph) == 48 and sum(v["included"] for v in graph) == 44 and max(offsets) < 0.05
    seen = {pano[1][:2] for pano in panoramas.values()}
    assert all(min(math.dist(end[:2], s) for s in seen) < 0.05 for p in c.portals for end in p.ends)
    linked: dict[str, set[str]] = {room.id: set() for room in scene.rooms}
    for portal in c.portals:
        linked[portal.rooms[0]].add(portal.rooms[1])
        linked[portal.rooms[1]].add(portal.rooms[0])
    reached, frontier = {"r0"}, ["r0"]
    while frontier:
        for other in linked[frontier.pop()] - reached:
            reached.add(other)
            frontier.append(other)
    assert reached == set(linked) and len(reached) == 10  # one connected graph over the house's rooms


def test_real_matterport_graph_shifted_is_an_error(mp3d_data: Path, tmp_path: Path):
    graph = json.loads((mp3d_data / "17DRP5sb8fy_connectivity.json").read_text())
    graph[5]["pose"][3] += 1.0
    path = tmp_path / "shifted.json"
    path.write_text(json.dumps(graph))
    with pytest.raises(BeliefSceneError, match=r"does not match 17DRP5sb8fy.house: viewpoint \w+ lies (0.9|1.0)\d m"):
        connectivity_for(_load(mp3d_data / "17DRP5sb8fy.house"), path)


def test_real_gibson_map_of_another_building_is_an_error(gibson_scene: Callable[[str], SceneGraph], gibson_data: Path):
    with pytest.raises(BeliefSceneError, match="does not match scene Allensville"):
        connectivity_for(gibson_scene("Allensville"), gibson_data / "Benevolence" / "building.yaml")


# --- joining what the source leaves apart ----------------------------------------------------------------------


def _apart() -> SceneGraph:
    """Level 0: A (0-4 m), B 2 m east of it, C 10 m east of B; level 1 (3 m up): D above A. No stairs room."""
    rooms = (
        Room("A", box(0, 0, 4, 4), "bedroom"),
        Room("B", box(6, 0, 10, 4), "kitchen"),
        Room("C", box(20, 0, 24, 4), "bathroom"),
        Room("D", box(0, 0, 4, 4, z0=3.0), "office", level=1),
    )
    return SceneGraph("apart", rooms, source="test")


def test_rooms_left_apart_are_joined_rule_by_rule_each_warned_once():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = join_components(_apart(), Connectivity((), "test", False))
    assert [str(w.message) for w in caught] == [
        f"scene apart: 1 portal guessed, rooms joined where their boxes touch or lie within {GAP_M:g} m (a wall, "
        "a missing room): A-B",
        "scene apart: 1 portal guessed, levels joined at their nearest rooms (stairs guessed, 1.7 m per metre "
        "climbed): A-D",
    ]
    assert c.rules == ("nearby-boxes", "nearest-level")
    gap, climb = by_rooms(c)[frozenset("AB")], by_rooms(c)[frozenset("AD")]
    assert (gap.ends, gap.cost, gap.kind, gap.source) == (((4.0, 2.0, 0.0), (6.0, 2.0, 0.0)), 2.0, "passage",
                                                          "nearby-boxes")  # fmt: skip
    assert (climb.kind, climb.source, climb.ends) == ("stairs", "nearest-level", ((2.0, 2.0, 0.0), (2.0, 2.0, 3.0)))
    assert climb.cost == pytest.approx(STAIRS_M_PER_RISE * 3.0)
    assert frozenset("BC") not in by_rooms(c) and all("C" not in p.rooms for p in c.portals)  # 10 m: stays apart


def test_a_stairs_room_joins_its_levels_before_any_guess():
    scene = _apart()
    stairs = Room("S", Bounds((4.0, 3.0, 0.0), (5.0, 4.0, 5.5)), "staircase")  # between A and B, 5.5 m tall
    upper = Room("E", box(6, 0, 10, 4, z0=3.0), "bedroom", level=1)  # above B, 1 m from the stairs
    scene = replace(scene, rooms=(*scene.rooms[:3], stairs, upper))
    with pytest.warns(BeliefSceneWarning):
        c = join_components(scene, Connectivity((), "test", False))
    assert c.rules == ("nearby-boxes", "stairs-room")
    (flight,) = [p for p in c.portals if p.source == "stairs-room"]
    assert flight.rooms == ("S", "E") and flight.cost == pytest.approx(1.0 + STAIRS_M_PER_RISE * 3.0)


def test_a_building_in_one_piece_is_left_as_it_is(tiny: SceneGraph):
    given = Connectivity((Portal(("r1", "r2"), ((4.0, 2.0, 0.0), (4.0, 2.0, 0.0)), "door"),), "test", False)
    two = replace(tiny, rooms=tiny.rooms[:2])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert join_components(two, given) is given


def test_a_navigation_graph_gives_each_room_pair_a_bounded_number_of_passages(tmp_path: Path):
    """40 viewpoints in two rooms, all mutually walkable (400 lines between the rooms): two passages, the
    shortest line and one through an opening more than 2 m away."""
    left = [(f"a{k}", 0, (0.5 + 0.75 * (k % 4), 0.5 + 0.7 * (k // 4), 1.5)) for k in range(20)]
    right = [(f"b{k}", 1, (4.5 + 0.75 * (k % 4), 0.5 + 0.7 * (k // 4), 1.5)) for k in range(20)]
    house = _house(tmp_path, left + right)
    everyone = [_viewpoint(name, xyz, True, [True] * 40) for name, _, xyz in left + right]
    (tmp_path / "tiny_connectivity.json").write_text(json.dumps(everyone))
    with pytest.warns(BeliefSceneWarning, match="r2-r0"):  # r2 holds no viewpoint
        c = connectivity_for(_load(house))
    passages = [p for p in c.portals if p.source == "mp3d-navigation"]
    assert len(passages) == 2 and all(p.rooms == ("r0", "r1") for p in passages)
    assert passages[0].cost == pytest.approx(4.5 - 2.75)  # the shortest line between the rooms
    middles = [np.mean([p.ends[0][:2], p.ends[1][:2]], axis=0) for p in passages]
    assert math.dist(*middles) >= 2.0


def _components(scene: SceneGraph, c: Connectivity) -> int:
    parent = {room.id: room.id for room in scene.rooms}

    def find(k: str) -> str:
        while parent[k] != k:
            k = parent[k]
        return k

    for portal in c.portals:
        parent[find(portal.rooms[0])] = find(portal.rooms[1])
    return len({find(room.id) for room in scene.rooms})


def test_every_given_building_without_its_doors_is_one_piece(gibson_scene: Callable[[str], SceneGraph], tmp_path: Path):
    """The 16 door-less Gibson homes, and Benevolence and Collierville without their building.yaml (11 and 8
    rooms were cut off before the joining rules)."""
    homes = sorted((SHARED_DATA / "gibson3dsg-buildings").glob("gibson-b*.json"))
    if not homes:
        pytest.skip("../shared/data/gibson3dsg-buildings is not present")
    scenes = [load_any(path) for path in homes] + [gibson_scene(b) for b in ("Benevolence", "Collierville")]
    for scene in scenes:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BeliefSceneWarning)
            c = connectivity_for(scene, scene_path=tmp_path / f"3DSceneGraph_{scene.id}.npz")  # no map beside it
        assert c.source == "touching-boxes" and _components(scene, c) == 1, (scene.id, c.rules)
        assert all(p.source in ("touching-boxes", *JOIN_RULES) for p in c.portals)
