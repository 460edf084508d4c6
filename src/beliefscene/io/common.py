"""Helpers shared by the real-data sources: room adjacency and small parsing utilities."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.scene import Room

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]

ADJACENCY_GAP_M = 0.3
"""Rooms whose XY boxes are at most this far apart (metres) may be adjacent."""
ADJACENCY_SHARED_M = 0.3
"""...and they must share a stretch of wall at least this long, so rooms that meet at a corner are not."""


def _gap(lo_a: float, hi_a: float, lo_b: float, hi_b: float) -> float:
    """Distance between two intervals (negative: the length of their overlap)."""
    return max(lo_a - hi_b, lo_b - hi_a)


def rooms_adjacent(a: Room, b: Room, gap: float = ADJACENCY_GAP_M, shared: float = ADJACENCY_SHARED_M) -> bool:
    """Whether two rooms on the same level touch or overlap in XY (within ``gap``) along a wall of ``shared`` m."""
    if a.level != b.level:
        return False
    gap_x = _gap(a.bounds.min[0], a.bounds.max[0], b.bounds.min[0], b.bounds.max[0])
    gap_y = _gap(a.bounds.min[1], a.bounds.max[1], b.bounds.min[1], b.bounds.max[1])
    if gap_x > gap or gap_y > gap:
        return False
    return max(-gap_x, -gap_y) >= shared


def adjacency_edges(rooms: Sequence[Room], gap: float = ADJACENCY_GAP_M) -> tuple[tuple[str, str], ...]:
    """Room-room adjacency edges ``(id_a, id_b)`` (file order, each pair once) from the rooms' XY boxes:
    ``rooms_adjacent`` of every pair. Only pairs whose x-intervals come within ``gap`` are tested (a sweep
    over the rooms sorted by their x-minimum: O(n log n + candidate pairs), so 2 000 rooms take
    milliseconds); rooms with a non-finite box are tested against every room, as ``rooms_adjacent`` is."""
    if len(rooms) < 2:
        return ()
    lo = np.array([room.bounds.min[:2] for room in rooms], np.float64)  # [n, 2]
    hi = np.array([room.bounds.max[:2] for room in rooms], np.float64)
    levels: dict[object, int] = {}
    level = np.array([levels.setdefault(room.level, len(levels)) for room in rooms])
    first, second = _candidate_pairs(lo, hi, gap)
    keep = _adjacent_pairs(lo, hi, level, first, second, gap)
    pairs = sorted(zip(first[keep].tolist(), second[keep].tolist(), strict=True))
    return tuple((rooms[i].id, rooms[j].id) for i, j in pairs)


def _candidate_pairs(lo: FloatArray, hi: FloatArray, gap: float) -> tuple[IndexArray, IndexArray]:
    """Pairs ``(i, j)``, i < j in file order, that may be adjacent: x-intervals within ``gap`` of each other
    (a sweep over the rooms sorted by x-minimum), and every pair with a room whose box is not finite."""
    n = len(lo)
    finite = np.flatnonzero(np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1))
    order = finite[np.argsort(lo[finite, 0], kind="stable")]
    ends = np.searchsorted(lo[order, 0], hi[order, 0] + gap, side="right")  # exclusive, in sorted order
    counts = np.maximum(ends - np.arange(len(order)) - 1, 0)
    rank = np.repeat(np.arange(len(order)), counts)
    later = rank + 1 + np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    a, b = order[rank], order[later]
    odd = np.setdiff1d(np.arange(n), finite)  # against every other room
    rows, cols = np.repeat(odd, n), np.tile(np.arange(n), len(odd))
    rest = (rows != cols) & ~(np.isin(cols, odd) & (cols < rows))  # a pair of two odd rooms once
    a, b = np.concatenate([a, rows[rest]]), np.concatenate([b, cols[rest]])
    return np.minimum(a, b), np.maximum(a, b)


def _adjacent_pairs(
    lo: FloatArray, hi: FloatArray, level: IndexArray, first: IndexArray, second: IndexArray, gap: float
) -> NDArray[np.bool_]:
    """``rooms_adjacent(rooms[first], rooms[second])`` of each pair, with its comparisons as Python's ``max``
    makes them (a NaN bound gives what the pairwise test gives)."""
    before, after = lo[first] - hi[second], lo[second] - hi[first]  # [pairs, 2]
    gaps = np.where(after > before, after, before)  # _gap: max(lo_a - hi_b, lo_b - hi_a)
    overlap = np.where(-gaps[:, 1] > -gaps[:, 0], -gaps[:, 1], -gaps[:, 0])
    return (level[first] == level[second]) & ~(gaps > gap).any(axis=1) & (overlap >= ADJACENCY_SHARED_M)


def canonical_yaw(yaw: float, dx: float, dy: float) -> tuple[float, float, float]:
    """The same footprint with its yaw in (-pi/4, pi/4]: rotating by +-pi/2 swaps ``dx`` and ``dy``.

    Returns ``(yaw, dx, dy)``; yaws within 1e-6 rad of zero become exactly 0.
    """
    yaw = math.remainder(yaw, math.pi)  # a box is symmetric under a half turn
    if yaw > math.pi / 4 + 1e-9:
        yaw, dx, dy = yaw - math.pi / 2, dy, dx
    elif yaw <= -math.pi / 4 + 1e-9:
        yaw, dx, dy = yaw + math.pi / 2, dy, dx
    if abs(yaw) < 1e-6:
        yaw = 0.0
    return yaw, dx, dy
