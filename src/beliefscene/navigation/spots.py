"""Search spots inside a room and the tour that visits them.

``room_spots`` covers a room box with a square lattice (every point within the sensing radius of a spot),
at most ``MAX_ROOM_SPOTS`` spots: a room too large for that gets a coarser lattice, with a warning.
``order_spots`` is the in-room expected-distance order; ``tours`` solves many rooms together, batched by
size (exact over permutations up to ``EXHAUSTIVE_SPOTS`` spots, local search above).
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.navigation.local import improve, moves, window
from beliefscene.navigation.sequencing import (
    FloatArray,
    IndexArray,
    Sequencing,
    costs,
    greedy_rule,
    grow,
    nearest_rule,
)

__all__ = ["EXHAUSTIVE_SPOTS", "MAX_ROOM_SPOTS", "ZERO_MASS", "order_spots", "room_spots", "tours"]

EXHAUSTIVE_SPOTS = 6
"""In-room tours of at most this many spots are exact (every permutation is scored)."""
MAX_ROOM_SPOTS = 400
"""Spots per room at most (a 28 m square room at a 1 m radius); a larger room gets a coarser lattice."""
ZERO_MASS = 1e-12
"""A spot holding at most this share of the room's mass is dropped by ``room_spots``."""
BATCH_ELEMENTS = 1 << 22
"""Tours are solved in batches of about this many travel entries (or moves) at most."""


def _lattice(low: FloatArray, high: FloatArray, sensing_radius: float) -> tuple[int, int]:
    """Spots per side: spacing at most ``sqrt(2) * sensing_radius``, at most ``MAX_ROOM_SPOTS`` in all
    (then the spacing grows by one factor on both sides, warned)."""
    side = np.maximum(high - low, 0.0)
    counts = np.maximum(1, np.ceil(side / (np.sqrt(2.0) * sensing_radius) - 1e-9))
    if counts[0] * counts[1] <= MAX_ROOM_SPOTS:
        return int(counts[0]), int(counts[1])
    scale = math.sqrt(counts[0] * counts[1] / MAX_ROOM_SPOTS)
    coarse = np.maximum(1, np.floor(counts / scale)).astype(int)
    while coarse[0] * coarse[1] > MAX_ROOM_SPOTS:
        coarse[np.argmax(coarse)] -= 1
    spacing = float(np.max(side / coarse))
    warnings.warn(
        f"a room of {side[0]:.0f} x {side[1]:.0f} m needs {int(counts[0] * counts[1])} search spots at a "
        f"{sensing_radius:g} m radius; it gets {int(coarse[0] * coarse[1])} (MAX_ROOM_SPOTS), "
        f"{spacing:.1f} m apart, so spots no longer see all of it",
        BeliefSceneWarning,
        stacklevel=3,
    )
    return int(coarse[0]), int(coarse[1])


def room_spots(
    bounds_min_xy: ArrayLike,
    bounds_max_xy: ArrayLike,
    z: float,
    cell_probability: ArrayLike,
    sensing_radius: float,
) -> tuple[FloatArray, FloatArray]:
    """Search spots ``[k, 3]`` covering the room box and their probabilities ``[k]`` (sum 1).

    A square lattice of spacing at most ``sqrt(2) * sensing_radius`` (one spot per lattice rectangle, at its
    centre), so every point of the box is within the radius of a spot; at most ``MAX_ROOM_SPOTS`` spots (a
    coarser lattice, warned, for a larger room). Grid cell ``[row, col]`` of ``cell_probability``
    ``[rows, cols]``: row follows y, col follows x, origin at (x_min, y_min); its mass goes to the nearest
    spot. Spots without mass are dropped unless all are (then every spot is equally likely).
    """
    low = np.asarray(bounds_min_xy, np.float64)[:2]
    high = np.asarray(bounds_max_xy, np.float64)[:2]
    cells = np.asarray(cell_probability, np.float64)
    if cells.ndim != 2 or cells.size == 0 or not np.all(np.isfinite(cells)) or np.any(cells < 0):
        raise ValueError("cell_probability must be a non-empty 2-D grid of finite non-negative values")
    if not sensing_radius > 0 or np.any(high < low) or not np.all(np.isfinite(np.concatenate([low, high]))):
        raise ValueError("sensing_radius must be positive and bounds_max_xy >= bounds_min_xy, finite")
    nx, ny = _lattice(low, high, sensing_radius)
    # lattice rectangles are the Voronoi cells of their centres: a cell centre's nearest spot is its rectangle's
    col = np.minimum((np.arange(cells.shape[1]) + 0.5) * nx // cells.shape[1], nx - 1).astype(np.intp)
    row = np.minimum((np.arange(cells.shape[0]) + 0.5) * ny // cells.shape[0], ny - 1).astype(np.intp)
    mass = np.zeros(nx * ny)
    np.add.at(mass, (row[:, None] * nx + col[None, :]).ravel(), cells.ravel())
    gx, gy = np.meshgrid(np.arange(nx), np.arange(ny))
    spots = np.column_stack(
        [
            low[0] + (gx.ravel() + 0.5) * (high[0] - low[0]) / nx,
            low[1] + (gy.ravel() + 0.5) * (high[1] - low[1]) / ny,
            np.full(nx * ny, float(z)),
        ]
    )
    total = mass.sum()
    if total <= 0:
        return spots, np.full(nx * ny, 1.0 / (nx * ny))
    keep = mass > ZERO_MASS * total
    return spots[keep], mass[keep] / mass[keep].sum()


@lru_cache(maxsize=EXHAUSTIVE_SPOTS + 1)
def _permutations(k: int) -> IndexArray:
    """``[k!, k]`` every order of k spots."""
    return np.array(list(itertools.permutations(range(k))), np.intp).reshape(-1, k)


def _padded(entries: FloatArray, spot_sets: Sequence[FloatArray], weight_sets: Sequence[FloatArray]) -> Sequencing:
    """In-room problems (straight lines from ``entries`` ``[B, 3]``), padded to the largest room with spots of
    no mass that are free to enter and very costly to leave, so that they stay last."""
    size = max(len(s) for s in spot_sets)
    points, mass = np.zeros((len(spot_sets), size, 3)), np.zeros((len(spot_sets), size))
    real = np.zeros((len(spot_sets), size), bool)
    for row, (spots, weights) in enumerate(zip(spot_sets, weight_sets, strict=True)):
        points[row, : len(spots)], mass[row, : len(spots)], real[row, : len(spots)] = spots, weights, True
    sources = np.concatenate([points, entries[:, None, :]], axis=1)
    travel = np.linalg.norm(sources[:, :, None, :] - points[:, None, :, :], axis=3)
    leave_pad = np.concatenate([~real, np.zeros((len(real), 1), bool)], axis=1)[:, :, None]
    travel = np.where(real[:, None, :], np.where(leave_pad, 1e3 * (1.0 + travel.max()), travel), 0.0)
    zeros = np.zeros((len(spot_sets), size))
    return Sequencing(1, mass, travel, zeros, zeros)


def _exhaustive(seq: Sequencing) -> IndexArray:
    """The optimal orders ``[B, n]`` of small in-room problems, scoring every permutation."""
    orders = _permutations(seq.states)
    scores = costs(seq, np.broadcast_to(orders, (len(seq.mass), *orders.shape)))
    return orders[np.argmin(scores, axis=1)]


def _searched(seq: Sequencing) -> IndexArray:
    """Orders ``[B, n]`` of in-room problems: the better of the greedy and nearest seeds, locally improved."""
    seeds = np.stack([grow(seq, rule, allowed=seq.mass > 0) for rule in (greedy_rule, nearest_rule)], axis=1)
    best = np.argmin(costs(seq, seeds), axis=1)
    return improve(seq, seeds[np.arange(len(seeds)), best])


def _nearest_path(origin: FloatArray, points: FloatArray, left: list[int]) -> list[int]:
    """Indices ``left`` of ``points`` ``[k, 3]`` in nearest-neighbour order from ``origin``."""
    out: list[int] = []
    while left:
        pick = int(np.argmin(np.linalg.norm(points[left] - origin, axis=1)))
        out.append(left.pop(pick))
        origin = points[out[-1]]
    return out


def _batches(sizes: IndexArray) -> list[tuple[IndexArray, bool]]:
    """Groups of rooms solved together, by their number of spots of positive mass: each size up to
    ``EXHAUSTIVE_SPOTS`` exactly, larger ones by powers of two; each group cut to ``BATCH_ELEMENTS``."""
    groups: list[tuple[IndexArray, bool, int]] = []
    for k in range(1, EXHAUSTIVE_SPOTS + 1):
        groups.append((np.flatnonzero(sizes == k), True, math.factorial(k) * k))
    low = EXHAUSTIVE_SPOTS + 1
    while np.any(sizes >= low):
        high = 2 * low
        members = np.flatnonzero((sizes >= low) & (sizes < high))
        groups.append((members, False, high * high + len(moves(high - 1, 1, window(high - 1)).start)))
        low = high
    out: list[tuple[np.ndarray, bool]] = []
    for members, exact, per_room in groups:
        step = max(1, BATCH_ELEMENTS // per_room)
        out.extend((members[i : i + step], exact) for i in range(0, len(members), step))
    return [(members, exact) for members, exact in out if len(members)]


def tours(entries: FloatArray, spot_sets: Sequence[FloatArray], prob_sets: Sequence[FloatArray]) -> list[IndexArray]:
    """``order_spots`` of several rooms (``entries`` ``[B, 3]``) solved together: rooms of at most
    ``EXHAUSTIVE_SPOTS`` spots of positive probability exactly, the others by batched local search."""
    weight_sets = [p / p.sum() if p.sum() > 0 else np.zeros(len(p)) for p in prob_sets]
    positive = [np.flatnonzero(w > 0) for w in weight_sets]
    sizes = np.array([len(p) for p in positive], np.intp)
    orders = [np.zeros(0, np.intp) for _ in spot_sets]
    for group, exact in _batches(sizes):
        rooms = group.tolist()
        spots = [spot_sets[r][positive[r]] for r in rooms]
        seq = _padded(entries[group], spots, [weight_sets[r][positive[r]] for r in rooms])
        for row, room in zip(_exhaustive(seq) if exact else _searched(seq), rooms, strict=True):
            orders[room] = positive[room][row[row < sizes[room]]]
    for room, (entry, points) in enumerate(zip(entries, spot_sets, strict=True)):
        if len(positive[room]) < len(points):
            rest = np.flatnonzero(weight_sets[room] <= 0).tolist()
            last = points[orders[room][-1]] if len(orders[room]) else entry
            orders[room] = np.concatenate([orders[room], _nearest_path(last, points, rest)]).astype(np.intp)
    return orders


def order_spots(entry: ArrayLike, spots: ArrayLike, probs: ArrayLike) -> IndexArray:
    """The visiting order (a permutation ``[k]``) of ``spots`` ``[k, 3]`` from ``entry`` that minimises the
    in-room expected straight-line distance with found probabilities ``probs`` ``[k]`` (normalised here).
    Exact for at most ``EXHAUSTIVE_SPOTS`` spots of positive probability; above, the better of the greedy and
    nearest-neighbour orders improved by local search. Spots of zero probability come last, nearest first."""
    points = np.asarray(spots, np.float64).reshape(-1, 3)
    weights = np.asarray(probs, np.float64).reshape(-1)
    if len(points) == 0 or len(weights) != len(points) or np.any(weights < 0):
        raise ValueError("order_spots needs at least one spot and one non-negative probability per spot")
    return tours(np.asarray(entry, np.float64).reshape(1, 3), [points], [weights])[0]
