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

Both choices were made on the procedural validation split (``docs/search.md``): ordering a quarter
of the cells costs the same on average as ordering all of them and cuts the searches that cost more
than half the room by a factor of eight; mixing ``q`` with the uniform map made it worse.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

HALF_SIZES = np.arange(6)
"""Object half-sizes in cells (a square of side 2h + 1: 1 to 11 cells), each equally likely a priori."""

STRICT_FRACTION = 0.25
"""Share of the room's cells the plan orders; the rest are tied (random order)."""


def _box_sums(p: NDArray[np.float64], halves: NDArray[np.int64]) -> NDArray[np.float64]:
    """For maps ``[M, K, S, S]`` (one per half-size), the sum over the square of half-size
    ``halves[k]`` around every cell, ``[M, K, S, S]``, via 2-D prefix sums."""
    m, k, s, _ = p.shape
    prefix = np.zeros((m, k, s + 1, s + 1))
    prefix[:, :, 1:, 1:] = p.cumsum(2).cumsum(3)
    idx = np.arange(s)
    lo = np.clip(idx[None, :] - halves[:, None], 0, s)  # [K, S]
    hi = np.clip(idx[None, :] + halves[:, None] + 1, 0, s)
    kk = np.arange(k)[:, None, None]
    rows_hi, rows_lo = hi[:, :, None], lo[:, :, None]
    cols_hi, cols_lo = hi[:, None, :], lo[:, None, :]
    return (
        prefix[:, kk, rows_hi, cols_hi]
        - prefix[:, kk, rows_lo, cols_hi]
        - prefix[:, kk, rows_hi, cols_lo]
        + prefix[:, kk, rows_lo, cols_lo]
    )


def plan_scores(distribution: NDArray[np.floating], strict_fraction: float = STRICT_FRACTION) -> NDArray[np.float64]:
    """Search-plan scores ``[M, S, S]`` of search distributions ``[M, S, S]`` (higher = visited earlier).

    The first ``ceil(strict_fraction * S * S)`` cells of each plan score ``S*S, S*S - 1, ...`` in
    visiting order; all other cells score 0 (one tie group). Ranking cells by these scores is the plan.
    """
    q = np.clip(np.asarray(distribution, np.float64), 0.0, None)
    if q.ndim != 3 or q.shape[1] != q.shape[2]:
        raise ValueError(f"expected search distributions [M, S, S], got {q.shape}")
    m, s, _ = q.shape
    n = s * s
    mass = q.reshape(m, n).sum(1)[:, None, None]
    q = np.where(mass > 0, q / np.where(mass > 0, mass, 1.0), 1.0 / n)
    halves = HALF_SIZES
    p = np.repeat(q[:, None] / len(halves), len(halves), axis=1)  # [M, K, S, S] joint over (size, centre)
    scores = np.zeros((m, n))
    visited = np.zeros((m, n), bool)
    rows, cols = np.divmod(np.arange(n), s)
    strict = int(np.ceil(strict_fraction * n))
    tie_break = 1e-9 * q.reshape(m, n)  # equal chances: the more likely centre first
    for step in range(strict):
        found = _box_sums(p, halves).sum(1).reshape(m, n) + tie_break
        found[visited] = -np.inf
        cell = found.argmax(1)  # [M]
        visited[np.arange(m), cell] = True
        scores[np.arange(m), cell] = n - step
        r, c = rows[cell], cols[cell]
        # a miss at (r, c) rules out every square of half-size h centred within h of it
        near_r = np.abs(rows[None, None, :] - r[:, None, None]) <= halves[None, :, None]  # [M, K, N]
        near_c = np.abs(cols[None, None, :] - c[:, None, None]) <= halves[None, :, None]
        p = np.where((near_r & near_c).reshape(m, len(halves), s, s), 0.0, p)
        total = p.reshape(m, -1).sum(1)
        p = p / np.where(total > 0, total, 1.0)[:, None, None, None]
    return scores.reshape(m, s, s)


def plan_pairs(
    search: NDArray[np.floating], rooms: NDArray[np.int64], classes: NDArray[np.int64]
) -> NDArray[np.float32]:
    """``[R, C, S, S]`` with the plan scores of the maps ``search[rooms[i], classes[i]]`` (each distinct
    pair planned once) and zeros elsewhere: what evaluation needs for the hidden objects of a batch."""
    out = np.zeros(search.shape, np.float32)
    pairs = np.unique(np.stack([np.asarray(rooms, np.int64), np.asarray(classes, np.int64)], 1), axis=0)
    if len(pairs):
        out[pairs[:, 0], pairs[:, 1]] = plan_scores(search[pairs[:, 0], pairs[:, 1]])
    return out
