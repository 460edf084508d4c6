"""Calibration of the presence probabilities of ``presence.unseen_presence``, and the metrics that measure it.

``calibrate(p, typed)`` maps the raw P(an unseen instance of the class is in the room | what the room
shows) through a strictly increasing piecewise-linear function whose knots are stored in
``resources/presence_calibration.json`` (room type not given) or
``resources/presence_calibration_typed.json`` (given), both of ``completeness.hidden_presence`` claims
(``x`` raw, ``y`` calibrated; ``x`` runs from 0 to 1, ``y`` from 0 up). Strictly increasing, so a
threshold mapped through the same function selects the same claims and the order of the claims is kept.

How the tables were fitted (``beliefscene lab calibrate-presence [--typed]``; never on real data): the
validation split (the 80/10/10 rule of ``data.dataset.assign_splits``) of the shipped model's
procedural dataset (3 000 buildings, seed 1, domain-randomised as the training data); in every
building, for 3 seeds, a third of the objects whose label maps to a class is hidden
(``scripts/proposals_real.py``'s protocol), and every room, holding only its visible objects and
with its type not given (or given), claims ``unseen_presence`` for every class but doors and windows;
the outcome is whether a hidden object of the class is in the room. Claims of both settings (the
labeller's vocabulary judged from the whole building and from the room alone) are pooled, grouped
by raw probability into runs of a group size chosen by cross-validation (500, 1 000 or 2 000), and
fitted by isotonic regression (``pool_adjacent_violators``, weighted by count): each block of the fit
maps its range of raw claims to its observed rate, the gaps between blocks are linear, (0, 0) and
(1, 1) close the map, and 0.1 % of the identity is mixed in so that it increases strictly
(``fit_isotonic``). Platt scaling (a logistic map of the logit) is compared too and loses in two-fold
cross-validation over the procedural validation buildings (untyped: ECE 0.021 against 0.009, Brier 0.02922
against 0.02897; typed: 0.026 against 0.002): no logistic map of the logit follows the raw claims.
Each table records its fit (``fitted_on``, ``held_out_2_fold``); ``scripts/calibration_report.py``
measures them on the procedural test split and the real buildings (``benchmarks/results/calibration.json``).

Metrics are ``f(y_true, y_pred)``: ``expected_calibration_error``, ``max_bin_error``,
``brier_score`` and the ``reliability`` table behind them.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import read_json

FORMAT = "beliefscene.presence_calibration/1"
RESOURCES = {False: "resources/presence_calibration.json", True: "resources/presence_calibration_typed.json"}
"""Room type given (``True``) or not -> the shipped table of ``completeness.hidden_presence`` claims."""

BINS = 10
"""Equal-width bins over [0, 1] of the calibration metrics."""

ECE_FROM = 0.1
"""``expected_calibration_error`` counts the claims whose probability is at least this (the rare
classes' tiny claims would otherwise swamp it)."""

MIN_BIN_CLAIMS = 100
"""``max_bin_error`` looks at bins holding at least this many claims."""

MIN_GROUP = 2000
"""Claims per group (consecutive by raw probability) that the isotonic fit starts from."""

IDENTITY_SHARE = 1e-3
"""Share of the identity mixed into the isotonic map, so that it increases strictly (moves no
probability by more than 0.001)."""

Knots = tuple[NDArray[np.float64], NDArray[np.float64]]
"""``(x, y)``: a piecewise-linear map's knots, ``x`` strictly increasing from 0 to 1."""


# ----------------------------------------------------------------------------------------- the map


def check_knots(x: ArrayLike, y: ArrayLike, where: str = "calibration table") -> Knots:
    """The knots as float arrays, or ``BeliefSceneError`` unless they make a strictly increasing map of
    [0, 1] into [0, 1] that fixes 0: ``x`` strictly increasing from 0 to 1, ``y`` strictly increasing
    from 0, at most 1."""
    xs, ys = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if xs.ndim != 1 or xs.shape != ys.shape or len(xs) < 2:
        raise BeliefSceneError(f"{where}: x and y must be lists of the same length, at least 2")
    if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
        raise BeliefSceneError(f"{where}: knots must be finite")
    if xs[0] != 0.0 or xs[-1] != 1.0 or not (np.diff(xs) > 0).all():
        raise BeliefSceneError(f"{where}: x must increase strictly from 0 to 1")
    if ys[0] != 0.0 or ys[-1] > 1.0 or not (np.diff(ys) > 0).all():
        raise BeliefSceneError(f"{where}: y must increase strictly from 0 and stay at most 1")
    return xs, ys


def apply_knots(p: ArrayLike, knots: Knots) -> NDArray[np.float64]:
    """The piecewise-linear map of ``knots`` at ``p`` (any shape; clipped to [0, 1] first; NaN stays NaN)."""
    x, y = knots
    values = np.asarray(p, np.float64)
    return np.asarray(np.interp(np.clip(values, 0.0, 1.0), x, y), np.float64)


def read_table(path: str | Path) -> dict[str, Any]:
    """A calibration table file (``write_table``'s JSON), checked."""
    path = Path(path)
    return _checked(read_json(path, "calibration table"), str(path))


@lru_cache(maxsize=2)
def shipped_table(typed: bool = False) -> dict[str, Any]:
    """The shipped table of claims without (``resources/presence_calibration.json``) or with the room type
    (``resources/presence_calibration_typed.json``), read once."""
    resource = resources.files("beliefscene").joinpath(RESOURCES[typed])
    return _checked(json.loads(resource.read_text("utf-8")), f"beliefscene/{RESOURCES[typed]}")


def shipped_knots(typed: bool = False) -> Knots:
    """The knots of a shipped table (copies: the cached table is not exposed)."""
    table = shipped_table(typed)
    return np.array(table["x"], np.float64), np.array(table["y"], np.float64)


def calibrate(p: ArrayLike, typed: bool = False) -> NDArray[np.float64]:
    """Calibrated presence probabilities: the shipped map of claims without or with (``typed``) the room
    type at ``p`` (any shape, float64, the input is not changed)."""
    table = shipped_table(typed)
    return apply_knots(p, (np.asarray(table["x"], np.float64), np.asarray(table["y"], np.float64)))


def _checked(data: Any, where: str) -> dict[str, Any]:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise BeliefSceneError(f"{where}: not a presence calibration table (format {FORMAT!r})")
    check_knots(data.get("x", []), data.get("y", []), where)
    return data


# ------------------------------------------------------------------------------------------ fitting


def pool_adjacent_violators(
    values: ArrayLike, weights: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Isotonic (non-decreasing) least-squares fit of ``values`` in their given order, weighted.

    Returns the blocks: their fitted values (strictly increasing), their total weights and the index
    of each block's first value.
    """
    v = np.asarray(values, np.float64)
    w = np.ones_like(v) if weights is None else np.asarray(weights, np.float64)
    means: list[float] = []
    totals: list[float] = []
    starts: list[int] = []
    for i, (value, weight) in enumerate(zip(v, w, strict=True)):
        means.append(float(value))
        totals.append(float(weight))
        starts.append(i)
        while len(means) > 1 and means[-2] >= means[-1]:  # merge equal blocks too: strictly increasing
            weight_sum = totals[-2] + totals[-1]
            means[-2] = (means[-2] * totals[-2] + means[-1] * totals[-1]) / weight_sum
            totals[-2] = weight_sum
            del means[-1], totals[-1], starts[-1]
    return np.array(means), np.array(totals), np.array(starts, np.int64)


def fit_isotonic(
    y_true: ArrayLike, y_pred: ArrayLike, min_group: int = MIN_GROUP, identity_share: float = IDENTITY_SHARE
) -> Knots:
    """Knots of the isotonic map from claims ``y_pred`` to outcomes ``y_true`` (see the module docstring).

    The claims, sorted, are cut into groups of at least ``min_group`` (equal claims never split);
    ``pool_adjacent_violators`` fits the groups' observed rates weighted by their counts. Each block
    maps its claims (from its smallest to its largest) to its rate, the gaps between blocks are
    linear ramps, (0, 0) and (1, 1) close the map, and ``identity_share`` of the identity is mixed in
    so that it increases strictly.
    """
    y = np.asarray(y_true, np.float64).ravel()
    p = np.clip(np.asarray(y_pred, np.float64).ravel(), 0.0, 1.0)
    if len(p) == 0 or y.shape != p.shape:
        raise ValueError(f"{len(y)} outcomes for {len(p)} claims")
    if not 0.0 < identity_share < 1.0:
        raise ValueError(f"identity_share must be in (0, 1), got {identity_share}")
    order = np.argsort(p, kind="stable")
    p, y = p[order], y[order]
    cuts = [0]
    while cuts[-1] < len(p):
        end = min(cuts[-1] + max(1, min_group), len(p))
        cuts.append(int(np.searchsorted(p, p[end - 1], side="right")))  # keep equal claims together
    if len(cuts) > 2 and cuts[-1] - cuts[-2] < min_group // 2:  # a short last group joins the one before
        del cuts[-2]
    counts = np.diff(cuts).astype(np.float64)
    rate, _, first = pool_adjacent_violators(np.add.reduceat(y, cuts[:-1]) / counts, counts)
    bounds = np.array(cuts)[np.append(first, len(counts))]  # claim index range of each block
    xs, ys = [0.0], [0.0]
    for r, start, stop in zip(rate, bounds[:-1], bounds[1:], strict=True):
        for x in dict.fromkeys((float(p[start]), float(p[stop - 1]))):  # one knot when the block is one value
            if 0.0 < x < 1.0:
                xs.append(x)
                ys.append(float(r))
    xs.append(1.0)
    ys.append(1.0)
    x_arr = np.array(xs)
    return check_knots(x_arr, (1.0 - identity_share) * np.array(ys) + identity_share * x_arr)


def table_json(knots: Knots, provenance: dict[str, Any], digits: int = 6) -> dict[str, Any]:
    """The JSON object of a calibration table: knots rounded to ``digits``, dropping any knot that
    rounding makes equal to the one before (the map stays strictly increasing)."""
    x, y = (np.round(k, digits) for k in knots)
    keep = [0]
    for i in range(1, len(x)):
        if x[i] > x[keep[-1]] and y[i] > y[keep[-1]]:
            keep.append(i)
        elif i == len(x) - 1:  # (1, y) closes the map
            keep[-1] = i
    check_knots(x[keep], y[keep], "rounded knots")
    return {"format": FORMAT, **provenance, "x": x[keep].tolist(), "y": y[keep].tolist()}


# ------------------------------------------------------------------------------------------ metrics


def reliability(
    y_true: ArrayLike, y_pred: ArrayLike, bins: int = BINS
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Per equal-width bin of [0, 1] (1 in the last): claims, mean claim and observed rate ``[bins]`` each
    (NaN where a bin is empty)."""
    y = np.asarray(y_true, np.float64).ravel()
    p = np.asarray(y_pred, np.float64).ravel()
    if y.shape != p.shape:
        raise ValueError(f"{len(y)} outcomes for {len(p)} claims")
    index = np.clip((p * bins).astype(np.int64), 0, bins - 1)
    counts = np.bincount(index, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_p = np.bincount(index, p, minlength=bins) / counts
        rate = np.bincount(index, y, minlength=bins) / counts
    return counts, mean_p, rate


def expected_calibration_error(
    y_true: ArrayLike, y_pred: ArrayLike, bins: int = BINS, min_probability: float = ECE_FROM
) -> float:
    """Sum over equal-width bins of |mean claim - observed rate|, weighted by the bin's share of the
    claims; over the claims of at least ``min_probability`` (0 when there are none)."""
    y = np.asarray(y_true, np.float64).ravel()
    p = np.asarray(y_pred, np.float64).ravel()
    keep = p >= min_probability
    if not keep.any():
        return 0.0
    counts, mean_p, rate = reliability(y[keep], p[keep], bins)
    full = counts > 0
    return float(np.sum(counts[full] * np.abs(mean_p[full] - rate[full])) / counts.sum())


def max_bin_error(y_true: ArrayLike, y_pred: ArrayLike, bins: int = BINS, min_claims: int = MIN_BIN_CLAIMS) -> float:
    """The largest |mean claim - observed rate| over the equal-width bins holding at least ``min_claims``
    claims (0 when none does)."""
    counts, mean_p, rate = reliability(y_true, y_pred, bins)
    full = counts >= min_claims
    return float(np.max(np.abs(mean_p[full] - rate[full]))) if full.any() else 0.0


def brier_score(y_true: ArrayLike, y_pred: ArrayLike) -> float:
    """Mean squared difference between claims and outcomes."""
    y = np.asarray(y_true, np.float64).ravel()
    p = np.asarray(y_pred, np.float64).ravel()
    if y.shape != p.shape or len(y) == 0:
        raise ValueError(f"{len(y)} outcomes for {len(p)} claims")
    return float(np.mean((p - y) ** 2))
