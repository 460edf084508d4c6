"""The search planner: expected distance by hand, exactness against brute force, baselines, spots, coverage."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pytest

from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.navigation.local import apply_move, deltas, moves
from beliefscene.navigation.planner import (
    DENSE_ROOMS,
    ORDERS,
    RoomBelief,
    Vec3,
    Waypoint,
    expected_distance,
    plan_independent,
    plan_order,
    plan_orders,
    plan_rooms,
)
from beliefscene.navigation.sequencing import Sequencing, costs
from beliefscene.navigation.spots import MAX_ROOM_SPOTS, order_spots, room_spots

ORIGIN = (0.0, 0.0, 0.0)


class StraightLine:
    """Straight-line travel; points in the ``blocked`` rooms cannot be reached from anywhere else."""

    def __init__(self, blocked: Sequence[str] = ()) -> None:
        self.blocked = set(blocked)

    def distances(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> np.ndarray:
        a = np.array([p for p, _ in sources], np.float64).reshape(-1, 3)
        b = np.array([p for p, _ in targets], np.float64).reshape(-1, 3)
        out = np.linalg.norm(a[:, None] - b[None], axis=2)
        cut = np.array(
            [(r in self.blocked) != (s in self.blocked) for r, _ in sources for s in (t for _, t in targets)]
        )
        return np.where(cut.reshape(out.shape), np.inf, out)

    def legs(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> np.ndarray:
        return np.array([self.distances([s], [t])[0, 0] for s, t in zip(sources, targets, strict=True)])


def single(room: str, probability: float, x: float, y: float = 0.0) -> RoomBelief:
    """A room with one spot."""
    return RoomBelief(room, probability, np.array([[x, y, 0.0]]), np.ones(1))


def random_beliefs(rng: np.random.Generator, rooms: int, max_spots: int = 4, zero: float = 0.0) -> list[RoomBelief]:
    """Rooms scattered over 20 x 20 m, 1..max_spots spots each; a share ``zero`` of them has no probability."""
    probability = rng.dirichlet(np.ones(rooms)) * (rng.random(rooms) >= zero)
    beliefs = []
    for i in range(rooms):
        k = int(rng.integers(1, max_spots + 1))
        centre = rng.uniform(0, 20, 2)
        spots = np.column_stack([centre + rng.uniform(-2, 2, (k, 2)), np.zeros(k)])
        beliefs.append(RoomBelief(f"r{i}", float(probability[i]), spots, rng.dirichlet(np.ones(k))))
    return beliefs


def by_hand(points: Sequence[Vec3], masses: Sequence[float]) -> float:
    """E[D] of visiting ``points`` from the origin with found ``masses`` (summing to 1)."""
    total, found, here = 0.0, 0.0, np.zeros(3)
    for point, mass in zip(points, masses, strict=True):
        total += float(np.linalg.norm(np.asarray(point) - here)) * (1.0 - found)
        found, here = found + mass, np.asarray(point)
    return total


# --- expected distance by hand ---------------------------------------------------------------------------


def test_three_single_spot_rooms_by_hand() -> None:
    # A at x=1 (0.5), B at x=-2 (0.3), C at x=4 (0.2): A B C costs 1 + 3 * 0.5 + 6 * 0.2 = 3.7, the best of the six
    beliefs = [single("A", 0.5, 1.0), single("B", 0.3, -2.0), single("C", 0.2, 4.0)]
    plan = plan_rooms(ORIGIN, "A", beliefs, StraightLine())
    assert plan.room_order == ("A", "B", "C")
    assert plan.expected_distance == pytest.approx(3.7)
    assert [w.distance for w in plan.waypoints] == pytest.approx([1.0, 4.0, 10.0])
    assert [w.found_probability for w in plan.waypoints] == pytest.approx([0.5, 0.8, 1.0])
    assert plan.exact and plan.unreachable == () and plan.reachable_probability == pytest.approx(1.0)


def test_expected_distance_is_conditioned_on_the_reachable_mass() -> None:
    beliefs = [single("A", 0.25, 1.0), single("B", 0.15, -2.0), single("C", 0.1, 4.0)]  # half outside
    plan = plan_rooms(ORIGIN, "A", beliefs, StraightLine())
    assert plan.expected_distance == pytest.approx(3.7)
    assert plan.reachable_probability == pytest.approx(0.5)
    assert plan.waypoints[-1].found_probability == pytest.approx(1.0)


def test_two_rooms_with_a_tour_by_hand() -> None:
    # A: spots (1, 0) and (1, 2), 0.3 each; B: (-1, 0), 0.4. B then A forward: 1 + 2 * 0.6 + 2 * 0.3 = 2.8
    room_a = RoomBelief("A", 0.6, np.array([[1.0, 0.0, 0.0], [1.0, 2.0, 0.0]]), np.array([0.5, 0.5]))
    plan = plan_rooms(ORIGIN, "hall", [room_a, single("B", 0.4, -1.0)], StraightLine())
    assert plan.room_order == ("B", "A")
    assert [w.position for w in plan.waypoints] == [(-1.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 2.0, 0.0)]
    assert plan.expected_distance == pytest.approx(2.8)
    assert plan.expected_distance == pytest.approx(by_hand([w.position for w in plan.waypoints], [0.4, 0.3, 0.3]))


def test_expected_distance_scores_any_waypoint_sequence() -> None:
    waypoints = [Waypoint("A", (1.0, 0.0, 0.0), 1.0, 0.5), Waypoint("B", (-2.0, 0.0, 0.0), 4.0, 1.0)]
    assert expected_distance(waypoints) == pytest.approx(1.0 + 3.0 * 0.5)
    assert expected_distance([]) == 0.0


# --- exactness --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_programme_equals_brute_force_on_single_spot_rooms(seed: int) -> None:
    rng = np.random.default_rng(seed)
    beliefs = random_beliefs(rng, 7, max_spots=1)
    points = [tuple(b.spots[0]) for b in beliefs]
    best = min(
        by_hand([points[i] for i in order], [beliefs[i].probability for i in order])
        for order in itertools.permutations(range(7))
    )
    plan = plan_rooms(ORIGIN, "none", beliefs, StraightLine())
    assert plan.exact
    assert plan.expected_distance == pytest.approx(best)


@pytest.mark.parametrize("seed", [3, 4])
def test_programme_equals_brute_force_over_room_orders(seed: int) -> None:
    rng = np.random.default_rng(seed)
    beliefs = random_beliefs(rng, 6, max_spots=4)
    rooms = [b.room for b in beliefs]
    best = min(
        plan_order(ORIGIN, "r0", beliefs, StraightLine(), o).expected_distance for o in itertools.permutations(rooms)
    )
    plan = plan_rooms(ORIGIN, "r0", beliefs, StraightLine())
    assert plan.exact
    assert plan.expected_distance == pytest.approx(best, rel=1e-9)
    assert plan.expected_distance == pytest.approx(expected_distance(plan.waypoints))


@pytest.mark.parametrize("seed", range(5))
def test_optimal_is_never_worse_than_a_baseline(seed: int) -> None:
    rng = np.random.default_rng(10 + seed)
    plans = plan_orders(ORIGIN, "r0", random_beliefs(rng, 9, max_spots=5, zero=0.2), StraightLine(), seed=seed)
    assert plans["optimal"].exact and not any(plans[o].exact for o in ORDERS[1:])
    for order in ORDERS[1:]:
        assert plans["optimal"].expected_distance <= plans[order].expected_distance + 1e-9
        assert set(plans[order].room_order) == set(plans["optimal"].room_order)


def test_greedy_is_much_worse_than_optimal_on_decoys() -> None:
    # 9 cells holding 0.8 at x = 10..11, and decoys at x = -1, -3, -7, -15 each just heavy enough that the
    # greedy probability-per-metre rule prefers it to a cell: greedy walks 15 m away before the cells
    cell = 0.8 / 9
    beliefs = [single(f"cell{i}", cell, 10.0 + 0.5 * (i % 3), 0.5 * (i // 3)) for i in range(9)]
    x, gap = 0.0, 1.0
    for i in range(4):
        beliefs.append(single(f"decoy{i}", 1.5 * gap * cell / (10.0 - x), x - gap))
        x, gap = x - gap, 2 * gap
    assert sum(b.probability for b in beliefs) <= 1.0
    plans = plan_orders(ORIGIN, "hall", beliefs, StraightLine(), orders=("optimal", "greedy"))
    assert plans["greedy"].room_order[:4] == ("decoy0", "decoy1", "decoy2", "decoy3")
    assert plans["optimal"].room_order[0].startswith("cell")
    assert plans["greedy"].expected_distance > 2.0 * plans["optimal"].expected_distance


# --- the heuristic above the limit ------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_heuristic_is_not_worse_than_its_seeds(seed: int) -> None:
    rng = np.random.default_rng(20 + seed)
    plans = plan_orders(ORIGIN, "r0", random_beliefs(rng, 24, max_spots=9, zero=0.1), StraightLine())
    assert not plans["optimal"].exact
    for order in ("greedy", "nearest", "probability"):
        assert plans["optimal"].expected_distance <= plans[order].expected_distance + 1e-9


@pytest.mark.parametrize("seed", range(3))
def test_heuristic_is_close_to_the_optimum(seed: int) -> None:
    beliefs = random_beliefs(np.random.default_rng(30 + seed), 10, max_spots=4)
    exact = plan_rooms(ORIGIN, "r0", beliefs, StraightLine())
    searched = plan_rooms(ORIGIN, "r0", beliefs, StraightLine(), time_budget_ms=0)
    assert exact.exact and not searched.exact
    assert exact.expected_distance - 1e-9 <= searched.expected_distance <= 1.05 * exact.expected_distance


def test_fifteen_rooms_are_exact() -> None:
    beliefs = random_beliefs(np.random.default_rng(5), 15, max_spots=3)
    plan = plan_rooms(ORIGIN, "r0", beliefs, StraightLine(), time_budget_ms=math.inf)
    assert plan.exact and plan.method == "exact" and len(plan.room_order) == 15


@pytest.mark.parametrize("width", [1, 2])
def test_every_move_changes_the_objective_as_predicted(width: int) -> None:
    rng = np.random.default_rng(width)
    n, problems = 8, 3
    size = n * width
    seq = Sequencing(
        width,
        rng.dirichlet(np.ones(n), problems),
        rng.uniform(0, 10, (problems, size + 1, size)),
        rng.uniform(0, 3, (problems, size)),
        rng.uniform(0, 1, (problems, size)),
    )
    states = np.stack([rng.permutation(n) * width + rng.integers(0, width, n) for _ in range(problems)])
    moveset = moves(n, width)
    delta = deltas(seq, states, moveset)
    moved = np.stack([[apply_move(seq.flip, row, moveset, i) for i in range(delta.shape[1])] for row in states])
    base = costs(seq, states[:, None, :])
    assert np.allclose(costs(seq, moved) - base, delta, atol=1e-9)


# --- coverage and reachability ------------------------------------------------------------------------------


def test_unreachable_rooms_are_left_out_and_reported() -> None:
    beliefs = [single("A", 0.4, 1.0), single("B", 0.4, 3.0), single("C", 0.2, -1.0)]
    plan = plan_rooms(ORIGIN, "A", beliefs, StraightLine(blocked=["B"]))
    assert plan.unreachable == ("B",)
    assert "B" not in {w.room for w in plan.waypoints}
    assert plan.reachable_probability == pytest.approx(0.6)
    assert plan.waypoints[-1].found_probability == pytest.approx(1.0)
    assert plan.expected_distance == pytest.approx(by_hand([(1.0, 0, 0), (-1.0, 0, 0)], [2 / 3, 1 / 3]))


def test_zero_probability_rooms_are_covered_last_nearest_first() -> None:
    beliefs = [single("far", 0.0, 9.0), single("A", 0.7, 2.0), single("near", 0.0, -1.0), single("B", 0.3, -3.0)]
    for order in ORDERS:
        plan = plan_rooms(ORIGIN, "hall", beliefs, StraightLine(), order=order)
        assert plan.room_order[2:] == ("near", "far"), order
        assert plan.waypoints[1].found_probability == pytest.approx(1.0)


def test_no_mass_anywhere_gives_a_covering_nearest_first_walk() -> None:
    beliefs = [single("A", 0.0, 2.0), single("B", 0.0, -1.0)]
    plan = plan_rooms(ORIGIN, "hall", beliefs, StraightLine())
    assert plan.room_order == ("B", "A")
    assert plan.reachable_probability == 0.0
    assert plan.expected_distance == pytest.approx(4.0)  # the walk's length
    assert plan_rooms(ORIGIN, "hall", [], StraightLine()).waypoints == ()


def test_plan_order_follows_the_given_rooms_then_appends_the_rest() -> None:
    beliefs = [single("A", 0.5, 1.0), single("B", 0.3, -2.0), single("C", 0.2, 4.0), single("D", 0.0, 5.0)]
    plan = plan_order(ORIGIN, "A", beliefs, StraightLine(), ["C", "A"])
    assert plan.room_order == ("C", "A", "B", "D")
    assert plan.expected_distance == pytest.approx(by_hand([(4.0, 0, 0), (1.0, 0, 0), (-2.0, 0, 0)], [0.2, 0.5, 0.3]))
    with pytest.raises(ValueError, match="unknown"):
        plan_order(ORIGIN, "A", beliefs, StraightLine(), ["Z"])


def test_baselines_and_the_random_seed() -> None:
    # ratios from the start: A 0.2 / 1, B 0.5 / 2, C 0.3 / 5; from B: A 0.2 / 3 beats C 0.3 / 7
    beliefs = [single("A", 0.2, 1.0), single("B", 0.5, -2.0), single("C", 0.3, 5.0)]
    assert plan_rooms(ORIGIN, "A", beliefs, StraightLine(), order="probability").room_order == ("B", "C", "A")
    assert plan_rooms(ORIGIN, "A", beliefs, StraightLine(), order="nearest").room_order == ("A", "B", "C")
    assert plan_rooms(ORIGIN, "A", beliefs, StraightLine(), order="greedy").room_order == ("B", "A", "C")
    many = random_beliefs(np.random.default_rng(0), 8)
    first = plan_rooms(ORIGIN, "r0", many, StraightLine(), order="random", seed=3)
    assert first.room_order == plan_rooms(ORIGIN, "r0", many, StraightLine(), order="random", seed=3).room_order


def test_bad_arguments_raise() -> None:
    beliefs = [single("A", 0.5, 1.0)]
    with pytest.raises(ValueError, match="order"):
        plan_rooms(ORIGIN, "A", beliefs, StraightLine(), order="best")
    with pytest.raises(ValueError, match="time_budget_ms"):
        plan_rooms(ORIGIN, "A", beliefs, StraightLine(), time_budget_ms=-1.0)
    with pytest.raises(ValueError, match="repeated"):
        plan_rooms(ORIGIN, "A", beliefs * 2, StraightLine())
    with pytest.raises(ValueError, match="spots"):
        plan_rooms(ORIGIN, "A", [RoomBelief("A", 0.5, np.zeros((0, 3)), np.zeros(0))], StraightLine())


# --- spots ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("size", "radius"), [((4.0, 3.0), 1.0), ((10.0, 0.5), 0.7), ((0.3, 0.3), 2.0)])
def test_spot_lattice_covers_the_box(size: tuple[float, float], radius: float) -> None:
    low = np.array([1.0, -2.0])
    spots, probs = room_spots(low, low + size, 0.4, np.ones((16, 16)), radius)
    per_side = [max(1, math.ceil(s / (math.sqrt(2) * radius))) for s in size]
    assert len(spots) == per_side[0] * per_side[1]
    assert np.all(spots[:, 2] == 0.4)
    xs, ys = np.meshgrid(np.linspace(low[0], low[0] + size[0], 41), np.linspace(low[1], low[1] + size[1], 41))
    points = np.column_stack([xs.ravel(), ys.ravel()])
    nearest = np.min(np.linalg.norm(points[:, None] - spots[None, :, :2], axis=2), axis=1)
    assert nearest.max() <= radius + 1e-9
    assert probs.sum() == pytest.approx(1.0)


def test_spot_probability_goes_to_the_nearest_spot() -> None:
    cells = np.zeros((8, 8))
    cells[6, 1] = 3.0  # row 6 follows y: centre (x, y) = (1.5 * 0.5, 6.5 * 0.5) in a 4 x 4 m room at the origin
    cells[0, 7] = 1.0  # centre (3.75, 0.25)
    spots, probs = room_spots((0.0, 0.0), (4.0, 4.0), 0.0, cells, 1.0)  # 3 x 3 lattice
    assert probs.sum() == pytest.approx(1.0) and len(spots) == 2  # the empty spots are dropped
    for centre, mass in (((0.75, 3.25), 0.75), ((3.75, 0.25), 0.25)):
        expected = np.argmin(np.linalg.norm(spots[:, :2] - centre, axis=1))
        assert probs[expected] == pytest.approx(mass)


def test_spots_of_an_empty_heatmap_are_all_kept_uniform() -> None:
    spots, probs = room_spots((0.0, 0.0), (3.0, 3.0), 0.0, np.zeros((4, 4)), 1.0)
    assert len(spots) == 9 and np.allclose(probs, 1 / 9)
    with pytest.raises(ValueError):
        room_spots((0.0, 0.0), (3.0, 3.0), 0.0, -np.ones((4, 4)), 1.0)


# --- in-room order -----------------------------------------------------------------------------------------


def in_room(entry: np.ndarray, spots: np.ndarray, probs: np.ndarray, order: Sequence[int] | np.ndarray) -> float:
    """In-room expected distance of ``order``."""
    index = np.asarray(order, np.intp)
    points = np.vstack([entry, spots[index]])
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    found = np.concatenate([[0.0], np.cumsum(probs[index])[:-1]])
    return float(np.sum(steps * (1.0 - found)))


@pytest.mark.parametrize("k", [1, 2, 5, 6])
def test_order_spots_is_exact_for_small_rooms(k: int) -> None:
    rng = np.random.default_rng(k)
    entry, spots, probs = (
        np.zeros(3),
        np.column_stack([rng.uniform(0, 5, (k, 2)), np.zeros(k)]),
        rng.dirichlet(np.ones(k)),
    )
    order = order_spots(entry, spots, probs)
    best = min(in_room(entry, spots, probs, o) for o in itertools.permutations(range(k)))
    assert in_room(entry, spots, probs, order) == pytest.approx(best)


@pytest.mark.parametrize("k", [7, 9, 16])
def test_order_spots_of_larger_rooms_is_a_good_permutation(k: int) -> None:
    rng = np.random.default_rng(k)
    entry, spots, probs = (
        np.zeros(3),
        np.column_stack([rng.uniform(0, 5, (k, 2)), np.zeros(k)]),
        rng.dirichlet(np.ones(k)),
    )
    order = order_spots(entry, spots, probs)
    assert sorted(order.tolist()) == list(range(k))
    by_probability = np.argsort(-probs)
    assert in_room(entry, spots, probs, order) <= in_room(entry, spots, probs, by_probability) + 1e-9
    if k <= 7:
        best = min(in_room(entry, spots, probs, o) for o in itertools.permutations(range(k)))
        assert in_room(entry, spots, probs, order) <= 1.05 * best


def test_order_spots_visits_spots_without_mass_last_nearest_first() -> None:
    spots = np.array([[5.0, 0, 0], [1.0, 0, 0], [4.0, 0, 0], [2.0, 0, 0]])
    assert order_spots(np.zeros(3), spots, np.array([0.0, 0.0, 1.0, 0.0])).tolist() == [2, 0, 3, 1]
    assert order_spots(np.zeros(3), spots, np.zeros(4)).tolist() == [1, 3, 2, 0]


# --- the time budget and scale -------------------------------------------------------------------------------


def test_the_budget_chooses_exact_or_local_and_the_plan_says_which() -> None:
    beliefs = random_beliefs(np.random.default_rng(7), 13, max_spots=2)
    roomy = plan_rooms(ORIGIN, "r0", beliefs, StraightLine(), time_budget_ms=math.inf)
    tight = plan_rooms(ORIGIN, "r0", beliefs, StraightLine(), time_budget_ms=1.0)
    assert (roomy.method, roomy.exact, tight.method, tight.exact) == ("exact", True, "local", False)
    assert tight.time_budget_ms == 1.0 and roomy.planning_ms > 0
    assert roomy.expected_distance - 1e-9 <= tight.expected_distance <= 1.05 * roomy.expected_distance
    assert plan_rooms(ORIGIN, "r0", beliefs, StraightLine(), order="nearest").method == "nearest"
    assert plan_independent(ORIGIN, "r0", beliefs[:5], StraightLine()).method == "exact"  # 2 x 5 rooms fit 50 ms


def test_rooms_beyond_the_dense_core_are_swept_and_covered() -> None:
    rng = np.random.default_rng(8)
    rooms = DENSE_ROOMS + 30
    mass, (xs, ys) = rng.dirichlet(np.ones(rooms)), rng.uniform(0, 60, (2, rooms))
    beliefs = [single(f"r{i}", float(mass[i]), float(xs[i]), float(ys[i])) for i in range(rooms)]
    plan = plan_rooms(ORIGIN, "r0", beliefs, StraightLine())
    assert sorted(plan.room_order) == sorted(b.room for b in beliefs) and plan.method == "local"
    points = [w.position for w in plan.waypoints]
    legs = np.linalg.norm(np.diff(np.array([ORIGIN, *points]), axis=0), axis=1)
    assert [w.distance for w in plan.waypoints] == pytest.approx(np.cumsum(legs).tolist())
    masses = {b.room: b.probability for b in beliefs}
    assert plan.expected_distance == pytest.approx(by_hand(points, [masses[w.room] for w in plan.waypoints]))
    nearest = plan_rooms(ORIGIN, "r0", beliefs, StraightLine(), order="nearest")
    assert plan.expected_distance < nearest.expected_distance


def test_a_huge_room_gets_a_bounded_coarser_lattice_with_a_warning() -> None:
    with pytest.warns(BeliefSceneWarning, match="MAX_ROOM_SPOTS"):
        spots, probs = room_spots((0.0, 0.0), (100_000.0, 50_000.0), 0.0, np.ones((16, 16)), 1.0)
    assert 0 < len(spots) <= MAX_ROOM_SPOTS and probs.sum() == pytest.approx(1.0)
    assert spots[:, 0].max() < 100_000.0 and spots[:, 1].max() < 50_000.0
