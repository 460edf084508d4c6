"""Travel model: hand-computed distances and paths in the tiny building, agreement with a brute-force
shortest path, speed, and the real buildings when present."""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse.csgraph import csgraph_from_dense, shortest_path

from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.scene import Bounds, Room, SceneGraph, Vec3
from beliefscene.io.mp3d import load_house
from beliefscene.navigation.connectivity import connectivity_for
from beliefscene.navigation.portals import Connectivity, Portal
from beliefscene.navigation.travel import TravelModel

SQRT = math.sqrt


def door(a: str, b: str, x: float, y: float, z: float = 0.0) -> Portal:
    return Portal((a, b), ((x, y, z), (x, y, z)), "door")


@pytest.fixture
def model(tiny: SceneGraph) -> TravelModel:
    """Doors r1-r2 at (4, 1), r2-r3 at (8, 3), r1-r5 at (0.5, 3); stairs from (0.5, 3.5) in r5 to (3.5, 3.5, 3)
    in r4, 4 m; r6 has no door."""
    stairs = Portal(("r5", "r4"), ((0.5, 3.5, 0.0), (3.5, 3.5, 3.0)), "stairs", 4.0)
    portals = (door("r1", "r2", 4, 1), door("r2", "r3", 8, 3), door("r1", "r5", 0.5, 3), stairs)
    return TravelModel(tiny, Connectivity(portals, "test", False))


def test_hand_computed_distances(model: TravelModel):
    a, c, up = ((1.0, 1.0, 0.0), "r1"), ((11.0, 3.0, 0.0), "r3"), ((2.0, 2.0, 3.0), "r4")
    d = model.distances([a, c], [a, ((2.0, 2.0, 0.0), "r1"), c, up])
    a_to_c = 3 + SQRT(20) + 3  # (1, 1) -> door (4, 1) -> door (8, 3) -> (11, 3)
    climb = 0.5 + 4 + SQRT(4.5)  # the staircase from (0.5, 3) to its foot, the 4 m flight, (3.5, 3.5) -> (2, 2)
    expected = [
        [0.0, SQRT(2), a_to_c, SQRT(4.25) + climb],  # (1, 1) -> door (0.5, 3) -> ...
        [a_to_c, 3 + SQRT(20) + SQRT(5), 0.0, 3 + SQRT(20) + SQRT(16.25) + climb],
    ]
    assert d.shape == (2, 4) and d.dtype == np.float64
    np.testing.assert_allclose(d, expected, rtol=1e-12)


def test_paths_follow_the_portals(model: TravelModel):
    assert model.path((1, 1, 0), "r1", (11, 3, 0), "r3") == [(1, 1, 0), (4, 1, 0), (8, 3, 0), (11, 3, 0)]
    assert model.path((1, 1, 0), "r1", (2, 2, 0), "r1") == [(1, 1, 0), (2, 2, 0)]
    assert model.path((1, 1, 0), "r1", (2, 2, 3), "r4") == [(1, 1, 0), (0.5, 3, 0), (0.5, 3.5, 0), (3.5, 3.5, 3),
                                                            (2, 2, 3)]  # fmt: skip
    assert model.path((1, 1, 0), "r1", (21, 1, 0), "r6") == []


def test_stairs_cost_is_paid_once_each_way(model: TravelModel):
    foot, top = ((0.5, 3.5, 0.0), "r5"), ((3.5, 3.5, 3.0), "r4")
    np.testing.assert_allclose(model.distances([foot, top], [top, foot]), [[4.0, 0.0], [0.0, 4.0]])


def test_unreachable_rooms_give_inf(model: TravelModel):
    inside = ((21.0, 1.0, 0.0), "r6")
    d = model.distances([inside, ((1.0, 1.0, 0.0), "r1")], [((20.0, 0.0, 0.0), "r6"), ((2.0, 2.0, 0.0), "r4")])
    assert d[0, 0] == pytest.approx(SQRT(2)) and np.isinf(d[0, 1]) and np.isinf(d[1, 0]) and np.isfinite(d[1, 1])


def test_empty_queries_and_unknown_rooms(model: TravelModel, tiny: SceneGraph):
    assert model.distances([], [((1.0, 1.0, 0.0), "r1")]).shape == (0, 1)
    with pytest.raises(KeyError, match="'r9' is not a room"):
        model.distances([((1.0, 1.0, 0.0), "r9")], [])
    no_portals = TravelModel(tiny, Connectivity((), "test", False))
    np.testing.assert_allclose(no_portals.distances([((0, 0, 0), "r1")], [((3, 4, 0), "r1"), ((5, 0, 0), "r2")]),
                               [[5.0, np.inf]])  # fmt: skip


def test_room_at_picks_the_smallest_box_on_the_level_of_z(model: TravelModel):
    assert model.room_at((2.0, 2.0, 0.0)) == "r1"
    assert model.room_at((0.5, 3.5, 1.0)) == "r5"  # the staircase inside r1
    assert model.room_at((0.5, 3.5, 3.1)) == "r4"  # upstairs
    assert model.room_at((2.0, 2.0, 2.8)) == "r4"  # within LEVEL_TOLERANCE_M below r4's floor
    assert model.room_at((2.0, 2.0, -1.0)) == "r1"  # below every floor: the lowest level
    assert model.room_at((15.0, 1.0, 0.0)) is None


def _random_building(seed: int) -> tuple[SceneGraph, Connectivity]:
    """A 4 x 3 grid of 4 m rooms with random doors (some rooms cut off) and a stairs portal."""
    rng = np.random.default_rng(seed)
    rooms = [Room(f"r{i}{j}", Bounds((4.0 * i, 4.0 * j, 0.0), (4.0 * i + 4, 4.0 * j + 4, 2.5))) for i in range(4)
             for j in range(3)]  # fmt: skip
    portals = []
    for i in range(4):
        for j in range(3):
            if i < 3 and rng.random() < 0.7:
                portals.append(door(f"r{i}{j}", f"r{i + 1}{j}", 4.0 * i + 4, 4.0 * j + rng.uniform(0.5, 3.5)))
            if j < 2 and rng.random() < 0.6:
                portals.append(door(f"r{i}{j}", f"r{i}{j + 1}", 4.0 * i + rng.uniform(0.5, 3.5), 4.0 * j + 4))
    portals.append(Portal(("r00", "r32"), ((1.0, 1.0, 0.0), (13.0, 9.0, 0.0)), "passage", 20.0))
    return SceneGraph("random", tuple(rooms)), Connectivity(tuple(portals), "test", False)


def _brute_force(scene: SceneGraph, connectivity: Connectivity, points: list[tuple[Vec3, str]]) -> np.ndarray:
    """Dijkstra over portal ends and the points themselves, every pair in a room joined by a straight line."""
    nodes = [(p, r) for portal in connectivity.portals for p, r in zip(portal.ends, portal.rooms, strict=True)]
    nodes += points
    n = len(nodes)
    weight = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(n):
            if i != j and nodes[i][1] == nodes[j][1]:
                weight[i, j] = math.dist(nodes[i][0][:2], nodes[j][0][:2])
    for k, portal in enumerate(connectivity.portals):
        weight[2 * k, 2 * k + 1] = weight[2 * k + 1, 2 * k] = portal.cost
    dist = shortest_path(csgraph_from_dense(weight, null_value=np.inf), directed=False)
    first = n - len(points)
    return np.asarray(dist[first:, first:])


@pytest.mark.parametrize("seed", range(5))
def test_distances_agree_with_brute_force(seed: int):
    scene, connectivity = _random_building(seed)
    rng = np.random.default_rng(100 + seed)
    rooms = rng.integers(0, len(scene.rooms), 30)
    points: list[tuple[Vec3, str]] = []
    for k in rooms:
        lo = scene.rooms[k].bounds.min
        points.append(((lo[0] + 4 * rng.random(), lo[1] + 4 * rng.random(), 0.0), scene.rooms[k].id))
    model = TravelModel(scene, connectivity)
    got, want = model.distances(points, points), _brute_force(scene, connectivity, points)
    np.testing.assert_allclose(got, want, rtol=1e-9)
    for i, j in [(0, 1), (2, 7), (5, 29)]:
        line = model.path(points[i][0], points[i][1], points[j][0], points[j][1])
        if not np.isfinite(got[i, j]):
            assert line == []
            continue
        legs = sum(math.dist(p[:2], q[:2]) for p, q in itertools.pairwise(line))
        assert legs <= got[i, j] + 1e-9  # the passage's 20 m are more than its straight line


def _grid_building() -> tuple[SceneGraph, Connectivity]:
    """50 rooms (10 x 5 of 4 m) and 100 doors: every neighbour pair, 15 of them with a second door."""
    rooms = tuple(Room(f"r{i}_{j}", Bounds((4.0 * i, 4.0 * j, 0.0), (4.0 * i + 4, 4.0 * j + 4, 2.5)))
                  for i in range(10) for j in range(5))  # fmt: skip
    portals = [door(f"r{i}_{j}", f"r{i + 1}_{j}", 4.0 * i + 4, 4.0 * j + 1) for i in range(9) for j in range(5)]
    portals += [door(f"r{i}_{j}", f"r{i}_{j + 1}", 4.0 * i + 1, 4.0 * j + 4) for i in range(10) for j in range(4)]
    portals += [door(f"r{i}_{j}", f"r{i + 1}_{j}", 4.0 * i + 4, 4.0 * j + 3) for i in range(3) for j in range(5)]
    return SceneGraph("grid", rooms), Connectivity(tuple(portals), "test", False)


def test_two_thousand_by_two_thousand_queries_in_one_call():
    scene, connectivity = _grid_building()
    assert (len(scene.rooms), len(connectivity.portals)) == (50, 100)
    model = TravelModel(scene, connectivity)
    rng = np.random.default_rng(0)

    def points() -> list[tuple[Vec3, str]]:
        picked = [scene.rooms[k] for k in rng.integers(0, 50, 2000)]
        return [((r.bounds.min[0] + 4 * rng.random(), r.bounds.min[1] + 4 * rng.random(), 0.0), r.id) for r in picked]

    sources, targets = points(), points()
    d = model.distances(sources, targets)  # speed: benchmarks/bench_planner.py
    assert d.shape == (2000, 2000) and np.isfinite(d).all()
    assert np.allclose(d[:5, :5], model.distances(sources[:5], targets[:5]))


# --- the real buildings ----------------------------------------------------------------------------------------


def _centres(scene: SceneGraph) -> list[tuple[Vec3, str]]:
    return [(tuple((lo + hi) / 2 for lo, hi in zip(r.bounds.min, r.bounds.max, strict=True)), r.id)  # type: ignore[misc]
            for r in scene.rooms]  # fmt: skip


@pytest.mark.parametrize("building", ["Allensville", "Benevolence", "Collierville"])
def test_real_gibson_buildings_are_connected(gibson_scene: Callable[[str], SceneGraph], building: str):
    scene = gibson_scene(building)
    model = TravelModel(scene, connectivity_for(scene))
    centres = _centres(scene)
    d = model.distances(centres, centres)
    assert np.isfinite(d).all() and np.allclose(d, d.T)
    straight = np.array([[math.dist(a[:2], b[:2]) for b, _ in centres] for a, _ in centres])
    assert (d >= straight - 1e-9).all()
    if building == "Benevolence":  # the bathroom on floor 0 to the utility room on floor 2: two flights
        ids = [r for _, r in centres]
        assert d[ids.index("r1"), ids.index("r16")] > 4.468 + 4.205
        x, y, _ = centres[ids.index("r1")][0]
        assert [model.room_at((x, y, z)) for z in (-2.5, 0.2, 2.8)] == ["r1", "r12", "r5"]  # one room per floor


def test_real_matterport_house_is_connected(mp3d_data: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeliefSceneWarning)
        scene = load_house(mp3d_data / "17DRP5sb8fy.house")
    model = TravelModel(scene, connectivity_for(scene))
    centres = _centres(scene)
    assert np.isfinite(model.distances(centres, centres)).all()


@pytest.mark.parametrize("seed", range(3))
def test_legs_are_the_pairwise_distances(seed: int):
    scene, connectivity = _random_building(seed)
    rng = np.random.default_rng(200 + seed)
    points: list[tuple[Vec3, str]] = []
    for k in rng.integers(0, len(scene.rooms), 40):
        lo = scene.rooms[k].bounds.min
        points.append(((lo[0] + 4 * rng.random(), lo[1] + 4 * rng.random(), 0.0), scene.rooms[k].id))
    model = TravelModel(scene, connectivity)
    sources, targets = points[:20], points[20:]
    want = np.diagonal(model.distances(sources, targets))
    np.testing.assert_allclose(model.legs(sources, targets), want, rtol=1e-12)  # inf where cut off, too
    with pytest.raises(ValueError, match="pairs"):
        model.legs(sources, targets[:3])


def test_no_array_over_all_pairs_of_ends_on_a_large_grid():
    # 40 x 40 rooms, 3 120 doors: a query from one point runs one Dijkstra, not an all-pairs table
    rooms = tuple(Room(f"r{i}_{j}", Bounds((4.0 * i, 4.0 * j, 0.0), (4.0 * i + 4, 4.0 * j + 4, 2.5)))
                  for i in range(40) for j in range(40))  # fmt: skip
    portals = [door(f"r{i}_{j}", f"r{i + 1}_{j}", 4.0 * i + 4, 4.0 * j + 2) for i in range(39) for j in range(40)]
    portals += [door(f"r{i}_{j}", f"r{i}_{j + 1}", 4.0 * i + 2, 4.0 * j + 4) for i in range(40) for j in range(39)]
    model = TravelModel(SceneGraph("grid", rooms), Connectivity(tuple(portals), "test", False))
    d = model.distances([((2.0, 2.0, 0.0), "r0_0")], [((158.0, 158.0, 0.0), "r39_39"), ((2.0, 6.0, 0.0), "r0_1")])
    # 78 doors, door to door diagonally across a room (77 x 2 sqrt 2), 2 m to the first and from the last; next room: 4
    np.testing.assert_allclose(d, [[4.0 + 77 * 2 * SQRT(2), 4.0]])
    assert model.legs([((2.0, 2.0, 0.0), "r0_0")], [((158.0, 158.0, 0.0), "r39_39")]) == pytest.approx(d[0, 0])
