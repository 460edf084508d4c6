"""Tests of the evaluation metrics: properties, hand-computed values and brute-force references."""

from __future__ import annotations

import math

import numpy as np
import ot
import pytest
from scipy import stats
from scipy.optimize import linprog

from beliefscene.learning.metrics import (
    METRIC_NAMES,
    OBJECT_METRICS,
    ROOM_METRICS,
    cost_matrix,
    emd,
    energy_1d,
    energy_2d,
    frobenius,
    hit_at_10,
    hit_at_k,
    object_metrics,
    room_metrics,
    search_cost,
    summarise,
    wasserstein_1d,
    wasserstein_2d,
)


def _room(rng: np.random.Generator, classes: int = 4, grid: int = 5) -> np.ndarray:
    """A random sparse ``[C, S, S]`` map with classes 0 and 2 present."""
    y = np.zeros((classes, grid, grid))
    y[0, 1:3, 1:4] = 0.75
    y[2, 4, 0] = 1.0
    y[2, 0, 4] = 0.5
    return y


def _point(grid: int, row: int, col: int, classes: int = 1) -> np.ndarray:
    y = np.zeros((classes, grid, grid))
    y[0, row, col] = 1.0
    return y


# ---------------------------------------------------------------------------------------------
# registry and properties


def test_registry_names() -> None:
    assert set(ROOM_METRICS) | set(OBJECT_METRICS) == set(METRIC_NAMES)
    assert not set(ROOM_METRICS) & set(OBJECT_METRICS)
    assert len(METRIC_NAMES) == 8


@pytest.mark.parametrize("name", sorted(ROOM_METRICS))
def test_room_metric_zero_on_identical(name: str) -> None:
    y = _room(np.random.default_rng(0))
    value = ROOM_METRICS[name](y, y.copy())
    assert value is not None
    assert value == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", sorted(ROOM_METRICS))
def test_room_metric_symmetric(name: str) -> None:
    rng = np.random.default_rng(1)
    a = rng.random((3, 4, 4)) * (rng.random((3, 4, 4)) > 0.5)
    b = rng.random((3, 4, 4)) * (rng.random((3, 4, 4)) > 0.3)
    a[:, 0, 0] = b[:, 0, 0] = 0.2  # every class present on both sides
    ab, ba = ROOM_METRICS[name](a, b), ROOM_METRICS[name](b, a)
    assert ab is not None and ba is not None
    assert ab == pytest.approx(ba, rel=1e-9, abs=1e-12)
    assert ab > 0


def test_no_class_present_gives_none() -> None:
    y = np.zeros((3, 4, 4))
    p = np.random.default_rng(2).random((3, 4, 4))
    assert wasserstein_2d(y, p) is None
    assert energy_2d(y, p) is None
    assert room_metrics(y, p)["wasserstein_2d"] is None
    assert frobenius(y, p) == pytest.approx(np.linalg.norm(p))


def test_shape_mismatch_raises() -> None:
    with pytest.raises(ValueError):
        wasserstein_2d(np.zeros((2, 4, 4)), np.zeros((3, 4, 4)))
    with pytest.raises(ValueError):
        search_cost(np.zeros((1, 4, 4), bool), np.zeros((1, 4, 4)))  # empty footprint


# ---------------------------------------------------------------------------------------------
# hand-computed values


@pytest.mark.parametrize("grid", [4, 16])
def test_emd_point_mass_neighbour(grid: int) -> None:
    a, b = _point(grid, 2, 1), _point(grid, 2, 2)
    assert wasserstein_2d(a, b) == pytest.approx(1.0 / grid)
    assert wasserstein_2d(a, _point(grid, 3, 2)) == pytest.approx(math.sqrt(2) / grid)
    # energy of two point masses at distance d: sqrt(2 d)
    assert energy_2d(a, b) == pytest.approx(math.sqrt(2.0 / grid))


def test_emd_two_point_masses() -> None:
    grid = 8
    a = _point(grid, 0, 0)
    b = np.zeros_like(a)
    b[0, 0, 1] = b[0, 1, 0] = 0.5  # split into both neighbours: each half moves 1/S
    assert wasserstein_2d(a, b) == pytest.approx(1.0 / grid)
    c = np.zeros_like(a)
    c[0, 0, 0] = c[0, 0, 2] = 1.0
    d = np.zeros_like(a)
    d[0, 0, 1] = d[0, 0, 3] = 1.0  # two point masses each shifted by one cell
    assert wasserstein_2d(c, d) == pytest.approx(1.0 / grid)


def test_emd_averages_over_present_classes() -> None:
    grid = 4
    y = np.zeros((3, grid, grid))
    p = np.zeros((3, grid, grid))
    y[0, 0, 0], p[0, 0, 1] = 1.0, 1.0  # distance 1/S
    y[2, 0, 0], p[2, 0, 0] = 1.0, 5.0  # same place, other scale: 0
    p[1] = 1.0  # absent class ignored
    assert wasserstein_2d(y, p) == pytest.approx(0.5 / grid)


def test_zero_mass_prediction_is_uniform() -> None:
    y = _room(np.random.default_rng(3))
    zero = np.zeros_like(y)
    uniform = np.ones_like(y)
    assert wasserstein_2d(y, zero) == pytest.approx(wasserstein_2d(y, uniform))
    assert energy_2d(y, zero) == pytest.approx(energy_2d(y, uniform))


def test_negative_predictions_are_clipped() -> None:
    y = _room(np.random.default_rng(4))
    p = np.random.default_rng(5).random(y.shape) - 0.3
    assert wasserstein_2d(y, p) == pytest.approx(wasserstein_2d(y, np.clip(p, 0, None)))


def test_frobenius_known_difference() -> None:
    y = np.zeros((2, 4, 4))
    p = y.copy()
    p[0, 0, :] = 1.0  # four cells off by 1
    p[1, 3, 3] = -3.0
    assert frobenius(y, p) == pytest.approx(math.sqrt(4 + 9))


# ---------------------------------------------------------------------------------------------
# references: linear program, full EMD, SciPy


def test_emd_matches_linear_program() -> None:
    rng = np.random.default_rng(6)
    grid = 3
    n = grid * grid
    a = rng.random(n) * (rng.random(n) > 0.3)
    a[0] += 0.1
    b = rng.random(n)
    a, b = a / a.sum(), b / b.sum()
    cost = cost_matrix(grid)
    eq = np.zeros((2 * n, n * n))
    for i in range(n):
        eq[i, i * n : (i + 1) * n] = 1.0  # row sums = a
        eq[n + i, i::n] = 1.0  # column sums = b
    lp = linprog(cost.ravel(), A_eq=eq, b_eq=np.concatenate([a, b]), bounds=(0, None), method="highs")
    assert lp.success
    got = wasserstein_2d(a.reshape(1, grid, grid), b.reshape(1, grid, grid))
    assert got == pytest.approx(lp.fun, rel=1e-7)


def test_restricted_emd_equals_full_emd() -> None:
    rng = np.random.default_rng(7)
    cost = cost_matrix(16)
    for _ in range(5):
        a = np.zeros(256)
        a[rng.choice(256, 12, replace=False)] = rng.random(12)
        b = rng.random(256) * (rng.random(256) > 0.2)
        a, b = a / a.sum(), b / b.sum()
        assert emd(a, b, cost) == pytest.approx(float(ot.emd2(a, b, cost, numItermax=10**6)), rel=1e-9)


def test_cost_matrix_convention() -> None:
    cost = cost_matrix(4)
    # cell (row 0, col 0) centre (0.125, 0.125); cell (row 1, col 3) centre (0.875, 0.375)
    assert cost[0, 1 * 4 + 3] == pytest.approx(math.hypot(0.75, 0.25))
    assert not cost.flags.writeable
    assert cost_matrix(4) is cost  # cached per S


def test_2d_distances_match_scipy_in_one_dimension() -> None:
    """Mass on one row only: the 2-D distances reduce to SciPy's weighted 1-D distances along x."""
    rng = np.random.default_rng(8)
    grid = 8
    xs = (np.arange(grid) + 0.5) / grid
    for _ in range(3):
        ua, vb = rng.random(grid) * (rng.random(grid) > 0.4), rng.random(grid)
        ua[1] += 0.2
        y, p = np.zeros((1, grid, grid)), np.zeros((1, grid, grid))
        y[0, 5], p[0, 5] = ua, vb
        assert wasserstein_2d(y, p) == pytest.approx(stats.wasserstein_distance(xs, xs, ua, vb), rel=1e-9)
        assert energy_2d(y, p) == pytest.approx(stats.energy_distance(xs, xs, ua, vb), rel=1e-9)


def test_energy_2d_matches_brute_force() -> None:
    rng = np.random.default_rng(9)
    grid = 4
    a, b = rng.random((grid, grid)), rng.random((grid, grid)) * (rng.random((grid, grid)) > 0.5)
    b[0, 0] += 0.1
    pa, pb = a.ravel() / a.sum(), b.ravel() / b.sum()
    pts = [((c + 0.5) / grid, (r + 0.5) / grid) for r in range(grid) for c in range(grid)]

    def expect(p: np.ndarray, q: np.ndarray) -> float:
        return sum(p[i] * q[j] * math.dist(pts[i], pts[j]) for i in range(len(pts)) for j in range(len(pts)))

    want = math.sqrt(2 * expect(pa, pb) - expect(pa, pa) - expect(pb, pb))
    assert energy_2d(a[None], b[None]) == pytest.approx(want, rel=1e-9)


def test_1d_metrics_are_scipy_on_flattened_room() -> None:
    rng = np.random.default_rng(10)
    cases: list[tuple[np.ndarray, np.ndarray]] = [
        (_room(rng), rng.random((4, 5, 5)) * 0.1),
        (np.round(rng.random((3, 6, 6)), 1), np.round(rng.random((3, 6, 6)) - 0.2, 1)),  # many ties
        (rng.random((2, 16, 16)), rng.random((2, 16, 16)).astype(np.float32)),
    ]
    for y, p in cases:
        u, v = y.ravel().astype(np.float64), p.ravel().astype(np.float64)
        assert wasserstein_1d(y, p) == pytest.approx(stats.wasserstein_distance(u, v), rel=1e-9)
        assert energy_1d(y, p) == pytest.approx(stats.energy_distance(u, v), rel=1e-9)


def test_room_metrics_matches_registry() -> None:
    rng = np.random.default_rng(11)
    y, p = _room(rng), rng.random((4, 5, 5))
    together = room_metrics(y, p)
    assert set(together) == set(ROOM_METRICS)
    for name, fn in ROOM_METRICS.items():
        assert together[name] == pytest.approx(fn(y, p))


# ---------------------------------------------------------------------------------------------
# object-level metrics


def _footprint(grid: int, cells: list[tuple[int, int]]) -> np.ndarray:
    mask = np.zeros((1, grid, grid), bool)
    for r, c in cells:
        mask[0, r, c] = True
    return mask


@pytest.mark.parametrize("f", [1, 3, 7])
def test_search_cost_uniform_map(f: int) -> None:
    grid = 4
    n = grid * grid
    mask = _footprint(grid, [divmod(i, grid) for i in range(f)])
    assert search_cost(mask, np.full((1, grid, grid), 0.3))[0] == pytest.approx((n - f) / ((f + 1) * n))


def test_search_cost_perfect_and_worst_maps() -> None:
    grid = 4
    n = grid * grid
    mask = _footprint(grid, [(1, 1), (1, 2), (3, 0)])
    perfect = np.where(mask, 0.9, 0.1) + np.linspace(0, 0.01, n).reshape(1, grid, grid)
    assert search_cost(mask, perfect)[0] == 0.0
    assert hit_at_10(mask, perfect)[0] == 1.0
    worst = np.where(mask, 0.0, 1.0) + np.linspace(0, 0.01, n).reshape(1, grid, grid)
    assert search_cost(mask, worst)[0] == pytest.approx((n - 3) / n)
    assert hit_at_10(mask, worst)[0] == 0.0
    # identical inputs: the footprint itself as the predicted map
    assert search_cost(mask, mask.astype(float))[0] == 0.0


def test_search_cost_ties() -> None:
    grid = 2  # N = 4
    mask = _footprint(grid, [(0, 0)])
    pred = np.array([[[0.5, 0.5], [0.5, 0.1]]])  # tie group of 1 footprint + 2 other cells
    assert search_cost(mask, pred)[0] == pytest.approx((2 / 2) / 4)
    pred = np.array([[[0.2, 0.9], [0.2, 0.2]]])  # one cell above, then 1 footprint + 2 tied
    assert search_cost(mask, pred)[0] == pytest.approx((1 + 2 / 2) / 4)
    mask2 = _footprint(grid, [(0, 0), (1, 1)])
    pred = np.array([[[0.2, 0.9], [0.2, 0.7]]])  # best footprint cell 0.7 has one cell above it
    assert search_cost(mask2, pred)[0] == pytest.approx(1 / 4)


def test_search_cost_vectorised_over_objects() -> None:
    grid = 4
    masks = np.concatenate([_footprint(grid, [(0, 0)]), _footprint(grid, [(3, 3), (3, 2)])])
    preds = np.stack([np.full((grid, grid), 0.5), np.where(masks[1], 1.0, 0.0)])
    got = search_cost(masks, preds)
    assert got.shape == (2,)
    assert got == pytest.approx([15 / (2 * 16), 0.0])


def test_hit_at_10_ties() -> None:
    grid = 4  # N = 16
    one = _footprint(grid, [(2, 2)])
    flat = np.full((1, grid, grid), 0.5)
    assert hit_at_10(one, flat)[0] == pytest.approx(10 / 16)
    two = _footprint(grid, [(2, 2), (0, 1)])
    assert hit_at_10(two, flat)[0] == pytest.approx(1 - math.comb(14, 10) / math.comb(16, 10))
    # 8 cells above, then a tie group of 8 with one footprint cell: 2 places left
    pred = np.full((1, grid, grid), 0.5)
    pred[0, :2] = 1.0
    assert hit_at_10(one, pred)[0] == pytest.approx(2 / 8)
    assert hit_at_k(one, pred, k=8)[0] == 0.0
    assert hit_at_k(one, pred, k=16)[0] == 1.0


def test_hit_at_10_small_grid_always_hits() -> None:
    grid = 3  # 9 cells < 10
    mask = _footprint(grid, [(2, 2)])
    assert hit_at_10(mask, np.where(mask, 0.0, 1.0))[0] == 1.0


def test_object_metrics_picks_class_maps() -> None:
    grid = 4
    heatmap = np.zeros((3, grid, grid))
    heatmap[1, 0, 0] = 1.0
    masks = np.concatenate([_footprint(grid, [(0, 0)]), _footprint(grid, [(0, 0)])])
    got = object_metrics(masks, heatmap, np.array([1, 2]))
    assert got["search_cost"] == pytest.approx([0.0, 15 / (2 * 16)])
    assert got["hit_at_10"] == pytest.approx([1.0, 10 / 16])


# ---------------------------------------------------------------------------------------------
# statistics


def test_summarise_matches_scipy() -> None:
    data = [0.1, 0.4, 0.35, 0.8, 0.05, 0.6, 0.61, 0.2]
    got = summarise(data)
    desc = stats.describe(data)
    assert got["mean"] == pytest.approx(desc.mean)
    assert got["variance"] == pytest.approx(desc.variance)
    assert got["variance"] == pytest.approx(np.var(data, ddof=1))
    assert got["skewness"] == pytest.approx(stats.skew(data))
    assert got["kurtosis"] == pytest.approx(stats.kurtosis(data, fisher=True))
    assert set(got) == {"mean", "variance", "skewness", "kurtosis"}


def test_summarise_degenerate_and_none() -> None:
    assert summarise([2.5]) == {"mean": 2.5, "variance": 0.0, "skewness": 0.0, "kurtosis": 0.0}
    assert summarise([1.0, 1.0, 1.0]) == {"mean": 1.0, "variance": 0.0, "skewness": 0.0, "kurtosis": 0.0}
    assert summarise([None, 1.0, None, 3.0])["mean"] == pytest.approx(2.0)
    with pytest.raises(ValueError):
        summarise([])
    with pytest.raises(ValueError):
        summarise([None])
    with pytest.raises(ValueError):
        summarise([1.0, float("nan")])
