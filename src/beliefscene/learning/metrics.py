"""Evaluation metrics (``docs/design.md`` section 6): registries of ``f(y_true, y_pred)`` functions, statistics.

Room-level metrics take one room's ground truth and prediction, both ``[C, S, S]`` (grid convention of
``beliefscene.core.heatmaps``: row = y, col = x), and return a float. Object-level metrics take the
footprints of a room's ``h`` hidden objects ``[h, S, S]`` (bool) and the predicted heatmap of each
object's class ``[h, S, S]``, and return one float per object ``[h]``.

Conventions decided here (documented once):

- Distribution metrics (``wasserstein_2d``, ``energy_2d``) clip negative predicted values to 0 and
  normalise each class map to sum 1; a predicted map with zero mass for a class present in the
  ground truth counts as uniform over the room. They average over the classes present in
  ``y_true`` (sum > 0) and return ``None`` for a room with no ground-truth mass (never NaN, so
  reports stay valid JSON); ``summarise`` skips ``None``.
- Ground distance: Euclidean distance between cell centres in room-normalised [0, 1]^2
  coordinates, centre of ``(row, col)`` = ``((col + 0.5) / S, (row + 0.5) / S)``.
- ``wasserstein_1d``, ``energy_1d`` (the paper's presumed convention, for comparability only):
  SciPy's 1-D distances between all ``C * S * S`` raw cell values of the room, treated as two
  equal-size samples — one distance per room, like the paper's notation ``L_N(C)`` and like the
  Frobenius norm. (A per-present-class average reaches the paper's magnitudes just as easily on
  synthetic predictions, so the magnitudes cannot decide; the literal reading is kept.)
- ``search_cost`` and ``hit_at_10`` break ties between equal predicted values by the expected value
  under a uniformly random order of the tied cells.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable

import numpy as np
import ot
from numpy.typing import NDArray
from scipy import stats

FloatArray = NDArray[np.float64]
RoomMetric = Callable[[NDArray[np.floating], NDArray[np.floating]], float | None]
ObjectMetric = Callable[[NDArray[np.bool_], NDArray[np.floating]], FloatArray]

EMD_MAX_ITER = 1_000_000
"""Network-simplex iteration cap for ``ot.emd2`` (far above what S = 16 problems need)."""


# ---------------------------------------------------------------------------------------------
# geometry and normalisation


@functools.lru_cache(maxsize=8)
def cost_matrix(grid: int) -> FloatArray:
    """Read-only ``[S*S, S*S]`` Euclidean distances between cell centres in [0, 1]^2, cells row-major."""
    rows, cols = np.divmod(np.arange(grid * grid), grid)
    points = np.stack([(cols + 0.5) / grid, (rows + 0.5) / grid], axis=1)
    diff = points[:, None, :] - points[None, :, :]
    dist = np.sqrt((diff**2).sum(-1))
    dist.setflags(write=False)
    return dist


def _check_room(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> None:
    """Raise ``ValueError`` unless both are ``[C, S, S]`` of the same shape."""
    if y_true.shape != y_pred.shape or y_true.ndim != 3 or y_true.shape[1] != y_true.shape[2]:
        raise ValueError(f"expected two [C, S, S] arrays of one shape, got {y_true.shape} and {y_pred.shape}")


def normalised_present(
    y_true: NDArray[np.floating], y_pred: NDArray[np.floating]
) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """Present classes ``[k]`` and their maps normalised to sum 1, flattened: true ``[k, S*S]``, pred ``[k, S*S]``.

    Negative predictions are clipped to 0; a zero-mass predicted map becomes uniform.
    """
    _check_room(y_true, y_pred)
    num_classes, grid, _ = y_true.shape
    true = np.clip(np.asarray(y_true, np.float64).reshape(num_classes, grid * grid), 0.0, None)
    mass = true.sum(1)
    present = np.flatnonzero(mass > 0)
    a = true[present] / mass[present, None]
    pred = np.clip(np.asarray(y_pred, np.float64).reshape(num_classes, grid * grid)[present], 0.0, None)
    pred_mass = pred.sum(1)
    empty = pred_mass <= 0
    pred[empty] = 1.0
    pred_mass[empty] = grid * grid
    return present, a, pred / pred_mass[:, None]


# ---------------------------------------------------------------------------------------------
# distances between two normalised distributions on the grid


def emd(a: FloatArray, b: FloatArray, cost: FloatArray) -> float:
    """Exact earth mover's distance between distributions ``a``, ``b`` ``[N]`` (sum 1) under ``cost`` ``[N, N]``.

    The problem is restricted to the cells with mass on each side (exact: empty rows and columns
    carry no flow); a single-cell side has the closed form ``sum_j b_j cost[i, j]``.
    """
    ia, ib = np.flatnonzero(a > 0), np.flatnonzero(b > 0)
    if len(ia) == 1:
        return float(cost[ia[0], ib] @ b[ib])
    if len(ib) == 1:
        return float(cost[ia, ib[0]] @ a[ia])
    sub = np.ascontiguousarray(cost[np.ix_(ia, ib)])
    # renormalise the restricted marginals so POT's marginal check sees equal sums exactly
    return float(ot.emd2(a[ia] / a[ia].sum(), b[ib] / b[ib].sum(), sub, numItermax=EMD_MAX_ITER))


def energy_rows(a: FloatArray, b: FloatArray, cost: FloatArray) -> FloatArray:
    """Energy distance per row of ``a``, ``b`` ``[k, N]`` (rows sum 1) with ground distance ``cost`` ``[N, N]``.

    SciPy's convention: ``sqrt(2 E|X-Y| - E|X-X'| - E|Y-Y'|)``, tiny negatives (round-off) clipped to 0.
    """
    ad, bd = a @ cost, b @ cost
    value = 2.0 * (ad * b).sum(1) - (ad * a).sum(1) - (bd * b).sum(1)
    return np.sqrt(np.clip(value, 0.0, None))


# ---------------------------------------------------------------------------------------------
# room-level metrics: f(y_true [C, S, S], y_pred [C, S, S]) -> float


def _mean_emd(a: FloatArray, b: FloatArray, grid: int) -> float | None:
    """Mean EMD over the rows of normalised maps ``a``, ``b`` ``[k, S*S]``; ``None`` for no rows."""
    cost = cost_matrix(grid)
    return float(np.mean([emd(a[i], b[i], cost) for i in range(len(a))])) if len(a) else None


def _mean_energy(a: FloatArray, b: FloatArray, grid: int) -> float | None:
    """Mean 2-D energy distance over the rows of normalised maps ``a``, ``b`` ``[k, S*S]``; ``None`` for no rows."""
    return float(energy_rows(a, b, cost_matrix(grid)).mean()) if len(a) else None


def wasserstein_2d(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> float | None:
    """Mean over present classes of the exact EMD (room-normalised units); ``None`` if no class is present."""
    _, a, b = normalised_present(y_true, y_pred)
    return _mean_emd(a, b, y_true.shape[-1])


def energy_2d(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> float | None:
    """Mean over present classes of the 2-D energy distance; ``None`` if no class is present."""
    _, a, b = normalised_present(y_true, y_pred)
    return _mean_energy(a, b, y_true.shape[-1])


def frobenius(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> float:
    """Frobenius norm of ``y_pred - y_true`` over the whole ``[C, S, S]`` tensor (raw values)."""
    _check_room(y_true, y_pred)
    return float(np.linalg.norm((np.asarray(y_pred, np.float64) - np.asarray(y_true, np.float64)).ravel()))


def flat_value_distances(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> tuple[float, float]:
    """SciPy's 1-D Wasserstein and energy distances between the room's ``C*S*S`` raw cell values.

    Exact equal-size-sample forms of ``scipy.stats.wasserstein_distance`` / ``energy_distance``
    (same results, a few times faster): ``W = mean |sort(u) - sort(v)|`` and
    ``E = sqrt(2 * integral (F_u - F_v)^2)`` over the merged sorted values.
    """
    _check_room(y_true, y_pred)
    su = np.sort(np.asarray(y_true, np.float64).ravel())
    sv = np.sort(np.asarray(y_pred, np.float64).ravel())
    merged = np.sort(np.concatenate([su, sv]), kind="stable")  # two sorted runs: a linear merge
    points = merged[:-1]
    cdf_gap = (np.searchsorted(su, points, "right") - np.searchsorted(sv, points, "right")) / su.size
    energy = math.sqrt(max(2.0 * float((cdf_gap * cdf_gap) @ np.diff(merged)), 0.0))
    return float(np.abs(su - sv).mean()), energy


def wasserstein_1d(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> float:
    """``scipy.stats.wasserstein_distance`` between the room's ``C*S*S`` raw cell values (no geometry)."""
    return flat_value_distances(y_true, y_pred)[0]


def energy_1d(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> float:
    """``scipy.stats.energy_distance`` between the room's ``C*S*S`` raw cell values (no geometry)."""
    return flat_value_distances(y_true, y_pred)[1]


# ---------------------------------------------------------------------------------------------
# object-level metrics: f(footprints [h, S, S] bool, y_pred [h, S, S]) -> [h]


def _tie_groups(
    footprints: NDArray[np.bool_], y_pred: NDArray[np.floating]
) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """Per object: cells ranked strictly above its best footprint cell, and in that cell's tie group the
    footprint and non-footprint counts ``g_f``, ``g_nf`` (each ``[h]``); plus N = S*S."""
    if footprints.shape != y_pred.shape or footprints.ndim != 3:
        raise ValueError(f"expected footprints and predictions [h, S, S], got {footprints.shape} and {y_pred.shape}")
    h = footprints.shape[0]
    n = footprints.shape[1] * footprints.shape[2]
    mask = np.asarray(footprints, bool).reshape(h, n)
    if not mask.any(1).all():
        raise ValueError("every hidden object needs a non-empty footprint")
    pred = np.asarray(y_pred, np.float64).reshape(h, n)
    if not np.isfinite(pred).all():
        raise ValueError("predicted heatmaps must be finite")
    best = np.where(mask, pred, -np.inf).max(1, keepdims=True)
    tie = pred == best
    above = (pred > best).sum(1).astype(np.float64)
    g_f = (tie & mask).sum(1).astype(np.float64)
    g_nf = (tie & ~mask).sum(1).astype(np.float64)
    return above, g_f, g_nf, n


def search_cost(footprints: NDArray[np.bool_], y_pred: NDArray[np.floating]) -> FloatArray:
    """Expected fraction of the room's cells searched before the first footprint cell, ``[h]`` in [0, 1).

    Cells are visited by descending predicted value, tied cells in uniformly random order:
    ``(above + g_nf / (g_f + 1)) / N``; a uniform map gives ``(N - f) / ((f + 1) N)``.
    """
    above, g_f, g_nf, n = _tie_groups(footprints, y_pred)
    return (above + g_nf / (g_f + 1.0)) / n


def hit_at_k(footprints: NDArray[np.bool_], y_pred: NDArray[np.floating], k: int = 10) -> FloatArray:
    """Probability that one of the ``k`` top-ranked cells is in the footprint, ``[h]`` in [0, 1].

    1 or 0 without ties; with a tie group across the top-k boundary, the expected value under a
    uniformly random order: ``1 - C(g_nf, r) / C(g_f + g_nf, r)`` with ``r`` free places left.
    """
    above, g_f, g_nf, _ = _tie_groups(footprints, y_pred)
    free = k - above  # places of the top k left for the tie group holding the best footprint cell
    group = g_f + g_nf
    miss = np.ones_like(above)
    for i in range(k):  # P(first r draws of the group are all non-footprint), r = free
        factor = np.clip((g_nf - i) / np.maximum(group - i, 1.0), 0.0, 1.0)
        miss = np.where(i < free, miss * factor, miss)
    return np.where(free > 0, 1.0 - miss, 0.0)


def search_over_half(footprints: NDArray[np.bool_], y_pred: NDArray[np.floating]) -> FloatArray:
    """1 where the search cost exceeds 0.5 (more than half the room searched first), else 0, ``[h]``:
    its mean is the share of catastrophic searches."""
    return (search_cost(footprints, y_pred) > 0.5).astype(np.float64)


def hit_at_10(footprints: NDArray[np.bool_], y_pred: NDArray[np.floating]) -> FloatArray:
    """``hit_at_k`` with k = 10."""
    return hit_at_k(footprints, y_pred, 10)


# ---------------------------------------------------------------------------------------------
# registry and batched helpers

ROOM_METRICS: dict[str, RoomMetric] = {
    "wasserstein_2d": wasserstein_2d,
    "energy_2d": energy_2d,
    "frobenius": frobenius,
    "wasserstein_1d": wasserstein_1d,
    "energy_1d": energy_1d,
}
"""Room-level metrics ``f(y_true [C, S, S], y_pred [C, S, S]) -> float | None`` (None: undefined, skip)."""

OBJECT_METRICS: dict[str, ObjectMetric] = {
    "search_cost": search_cost,
    "search_over_half": search_over_half,
    "hit_at_10": hit_at_10,
}
"""Object-level metrics ``f(footprints [h, S, S] bool, y_pred [h, S, S]) -> [h]``."""

METRIC_NAMES: tuple[str, ...] = (
    "wasserstein_2d",
    "energy_2d",
    "frobenius",
    "search_cost",
    "search_over_half",
    "hit_at_10",
    "wasserstein_1d",
    "energy_1d",
)
"""Report order of all metrics (``docs/design.md`` section 6)."""


def room_metrics(y_true: NDArray[np.floating], y_pred: NDArray[np.floating]) -> dict[str, float | None]:
    """All room-level metrics of one room at once (one normalisation shared by the 2-D distances)."""
    _, a, b = normalised_present(y_true, y_pred)
    grid = y_true.shape[-1]
    out: dict[str, float | None] = {"wasserstein_2d": _mean_emd(a, b, grid), "energy_2d": _mean_energy(a, b, grid)}
    out["frobenius"] = frobenius(y_true, y_pred)
    out["wasserstein_1d"], out["energy_1d"] = flat_value_distances(y_true, y_pred)
    return out


def object_metrics(
    footprints: NDArray[np.bool_], heatmap: NDArray[np.floating], classes: NDArray[np.int64]
) -> dict[str, FloatArray]:
    """All object-level metrics for a room's hidden objects: footprints ``[h, S, S]``, the room's predicted
    ``heatmap`` ``[C, S, S]`` and the objects' class indices ``[h]``; each value is ``[h]``."""
    y_pred = np.asarray(heatmap)[np.asarray(classes, np.int64)]
    return {name: fn(footprints, y_pred) for name, fn in OBJECT_METRICS.items()}


# ---------------------------------------------------------------------------------------------
# statistics


def summarise(values: Iterable[float | None]) -> dict[str, float]:
    """Mean, variance, skewness and kurtosis of per-sample values, as ``scipy.stats.describe`` computes them.

    Variance with ddof = 1; skewness and Fisher kurtosis (normal = 0) with SciPy's default
    ``bias=True``. ``None`` entries are skipped. Degenerate cases stay finite: one value gives
    variance 0; fewer than 2 values or zero variance give skewness and kurtosis 0. Raises
    ``ValueError`` on no values or a non-finite value.
    """
    data = np.array([v for v in values if v is not None], np.float64)
    if data.size == 0:
        raise ValueError("summarise needs at least one value")
    if not np.isfinite(data).all():
        raise ValueError("summarise got a non-finite value")
    mean = float(data.mean())
    if data.size < 2 or np.ptp(data) == 0:
        return {"mean": mean, "variance": 0.0, "skewness": 0.0, "kurtosis": 0.0}
    desc = stats.describe(data)
    skew, kurt = float(desc.skewness), float(desc.kurtosis)
    return {
        "mean": mean,
        "variance": float(desc.variance),
        "skewness": skew if math.isfinite(skew) else 0.0,
        "kurtosis": kurt if math.isfinite(kurt) else 0.0,
    }
