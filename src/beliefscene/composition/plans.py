"""Search plans: the order in which a robot visits a room's cells to find an object it has not seen.

A search distribution ``q`` ``[S, S]`` says where the object's centre is likely to be. Ranking the
cells by ``q`` is a poor order: it sweeps one region cell by cell, although an object covers
several cells, so that after a miss the neighbouring cells are unlikely too. ``plan_scores`` orders
the cells greedily by the probability of *finding* the object there given every miss so far: the
object is a square of unknown size (half-size ``h`` cells, ``h`` in ``HALF_SIZES``, with a prior
over ``h``), centred by ``q``; a miss at a cell rules out every (centre, size) that would have
covered it. The result starts with the likely region and spreads out like a coarse lattice whose
spacing shrinks, which finds large objects within a few cells.

The plan is hedged: only its first ``STRICT_FRACTION`` of the cells are ordered; the rest form one
tie group (visited in random order, the expected cost of ``metrics.search_cost``). An object of two
or more cells that the plan misses then costs at most about half the room, like a random search,
however wrong the distribution was.

The prior over the object's size (``half_size_prior``) puts half its weight on the class's typical
size in the room's cells (``classes.CLASS_SIZE_M``: a vase covers one cell of a large room, a bed
many) and spreads the rest evenly: a small object is then sought cell by cell where ``q`` is high
instead of on a coarse lattice.

These choices were made on the procedural validation split (``docs/search.md``): ordering a quarter
of the cells costs the same on average as ordering all of them and cuts the searches that cost more
than half the room by a factor of eight; mixing ``q`` with the uniform map made it worse; the size
prior cuts the mean search cost by 6 %.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.classes import CLASS_SIZE_M, DEFAULT_SIZE_M

HALF_SIZES = np.arange(6)
"""Object half-sizes in cells (a square of side 2h + 1: 1 to 11 cells)."""

SIZE_PRIOR_WEIGHT = 0.5
"""Weight of the class's typical size in the prior over ``HALF_SIZES`` (the rest: equal weights).
On the procedural validation split (150 samples): mean search cost 0.091 without it, 0.085 at 0.5,
0.084 at 0.8; 0.5 is the hedged of the two, for objects of untypical size."""

STRICT_FRACTION = 0.25
"""Share of the room's cells the plan orders; the rest are tied (random order)."""


PlanTables = tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]
"""What ``_plan_tables`` returns."""


@lru_cache(maxsize=4)
def _plan_tables(s: int) -> PlanTables:
    """Constants of the plans of an S x S grid: the flat indices, into the padded prefix sums
    ``[K, S + 1, S + 1]`` of one map, of the four corners of the square of every (half-size, cell)
    (``[K * S * S]`` each: bottom-right, top-right, bottom-left, top-left), and ``near`` ``[S, K, S]``:
    whether rows (or columns) i and j are at most ``HALF_SIZES[k]`` apart, ``near[i, k, j]``."""
    halves = HALF_SIZES
    k = len(halves)
    idx = np.arange(s)
    lo = np.clip(idx[None, :] - halves[:, None], 0, s)  # [K, S]
    hi = np.clip(idx[None, :] + halves[:, None] + 1, 0, s)
    base = (np.arange(k) * (s + 1) * (s + 1))[:, None, None]

    def corner(rows: NDArray[np.int64], cols: NDArray[np.int64]) -> NDArray[np.intp]:
        return np.asarray(base + rows[:, :, None] * (s + 1) + cols[:, None, :], np.intp).reshape(-1)

    near = np.abs(idx[:, None, None] - idx[None, None, :]) <= halves[None, :, None]
    tables = (corner(hi, hi), corner(lo, hi), corner(hi, lo), corner(lo, lo), near)
    for table in tables:
        table.setflags(write=False)
    return tables


def half_size_prior(
    class_names: Sequence[str], extents: NDArray[np.floating], grid: int, weight: float = SIZE_PRIOR_WEIGHT
) -> NDArray[np.float64]:
    """``[M, K]`` priors over ``HALF_SIZES`` for M objects: ``weight`` on the half-size (in cells) of
    the class's typical footprint (``classes.CLASS_SIZE_M``, its area as a square) in a room of XY
    ``extents`` ``[M, 2]`` (metres) on a ``grid`` x ``grid`` map, split between the two nearest
    half-sizes; ``1 - weight`` spread evenly. Rows sum to 1."""
    k = len(HALF_SIZES)
    extents = np.maximum(np.asarray(extents, np.float64).reshape(-1, 2), 1e-3)
    footprint = np.array([np.sqrt(np.prod(CLASS_SIZE_M.get(name, DEFAULT_SIZE_M)[:2])) for name in class_names])
    cell = np.sqrt(np.prod(extents, axis=1)) / grid
    half = np.clip((footprint / cell - 1.0) / 2.0, 0.0, k - 1.0)
    low = np.floor(half).astype(np.int64)
    high = np.minimum(low + 1, k - 1)
    prior = np.full((len(half), k), (1.0 - weight) / k)
    rows = np.arange(len(half))
    np.add.at(prior, (rows, low), weight * (1.0 - (half - low)))
    np.add.at(prior, (rows, high), weight * (half - low))
    return prior


def plan_scores(
    distribution: NDArray[np.floating],
    strict_fraction: float = STRICT_FRACTION,
    limit: int | None = None,
    size_prior: NDArray[np.floating] | None = None,
) -> NDArray[np.float64]:
    """Search-plan scores ``[M, S, S]`` of search distributions ``[M, S, S]`` (higher = visited earlier).

    The first ``ceil(strict_fraction * S * S)`` cells of each plan score ``S*S, S*S - 1, ...`` in
    visiting order; all other cells score 0 (one tie group). Ranking cells by these scores is the plan.
    ``limit``: order only the first ``limit`` of those cells (the others score 0): the greedy plan's
    first cells do not depend on the later ones, so they are the full plan's, for a fraction of the
    time (the ``CANDIDATES`` of a placed blind node need 8 of the 64 ordered cells of a 16 x 16 grid).
    ``size_prior`` ``[M, K]``: each object's prior over ``HALF_SIZES`` (``half_size_prior``; None:
    equal weights). The M plans are independent: planning maps together or one by one gives the same
    scores, and together is much faster (one pass of array operations per step for all of them).
    """
    q = np.clip(np.asarray(distribution, np.float64), 0.0, None)
    if q.ndim != 3 or q.shape[1] != q.shape[2]:
        raise ValueError(f"expected search distributions [M, S, S], got {q.shape}")
    m, s, _ = q.shape
    n = s * s
    k = len(HALF_SIZES)
    mass = q.reshape(m, n).sum(1)[:, None, None]
    q = np.where(mass > 0, q / np.where(mass > 0, mass, 1.0), 1.0 / n)
    corner_hh, corner_lh, corner_hl, corner_ll, near = _plan_tables(s)
    sizes = np.full((m, k), 1.0 / k) if size_prior is None else np.asarray(size_prior, np.float64)
    if sizes.shape != (m, k):
        raise ValueError(f"expected size priors [{m}, {k}], got {sizes.shape}")
    p = q[:, None] * sizes[:, :, None, None]  # [M, K, S, S] joint over (size, centre)
    prefix = np.zeros((m, k, s + 1, s + 1))  # 2-D prefix sums of p, a zero row and column first
    flat_prefix = prefix.reshape(m, -1)
    row_sums = np.empty((m, k, s, s))
    scores = np.zeros((m, n))
    visited = np.zeros((m, n), bool)
    strict = int(np.ceil(strict_fraction * n))
    strict = strict if limit is None else min(strict, max(0, int(limit)))
    tie_break = 1e-9 * q.reshape(m, n)  # equal chances: the more likely centre first
    plans = np.arange(m)
    rows, cols = np.divmod(np.arange(n), s)
    for step in range(strict):
        # probability of finding the object at each cell: the mass of every square covering it
        np.cumsum(p, axis=2, out=row_sums)
        np.cumsum(row_sums, axis=3, out=prefix[:, :, 1:, 1:])
        box = flat_prefix.take(corner_hh, axis=1)
        box -= flat_prefix.take(corner_lh, axis=1)
        box -= flat_prefix.take(corner_hl, axis=1)
        box += flat_prefix.take(corner_ll, axis=1)
        found = box.reshape(m, k, n).sum(1)
        found += tie_break
        found[visited] = -np.inf
        cell = found.argmax(1)  # [M]
        visited[plans, cell] = True
        scores[plans, cell] = n - step
        # a miss at the cell rules out every square of half-size h centred within h of it
        p[near[rows[cell]][:, :, :, None] & near[cols[cell]][:, :, None, :]] = 0.0
        total = p.reshape(m, -1).sum(1)
        p /= np.where(total > 0, total, 1.0)[:, None, None, None]
    return scores.reshape(m, s, s)


def plan_pairs(
    search: NDArray[np.floating],
    rooms: NDArray[np.int64],
    classes: NDArray[np.int64],
    extents: NDArray[np.floating],
    class_names: Sequence[str],
    size_prior_weight: float = SIZE_PRIOR_WEIGHT,
) -> NDArray[np.float32]:
    """``[R, C, S, S]`` with the plan scores of the maps ``search[rooms[i], classes[i]]`` (each distinct
    pair planned once, with the size prior of its class in its room: ``extents`` ``[R, 2]`` metres;
    ``size_prior_weight`` as in ``half_size_prior``, 0: every half-size equally likely) and zeros
    elsewhere: what evaluation needs for the hidden objects of a batch."""
    out = np.zeros(search.shape, np.float32)
    pairs = np.unique(np.stack([np.asarray(rooms, np.int64), np.asarray(classes, np.int64)], 1), axis=0)
    if len(pairs):
        names = [class_names[c] for c in pairs[:, 1]]
        prior = half_size_prior(names, np.asarray(extents)[pairs[:, 0]], search.shape[-1], size_prior_weight)
        out[pairs[:, 0], pairs[:, 1]] = plan_scores(search[pairs[:, 0], pairs[:, 1]], size_prior=prior)
    return out
