"""Search planner: the order of rooms and spots that minimises the expected distance until the target is found.

Objective (``SEARCH.md``): the plan visits spots k = 1, 2, ... where the target is found with mass p_k,
after travel d(k-1, k) along the travel model; ``E[D] = sum_k d(k-1, k) * (1 - sum_{j<k} p_j)``. The masses
are normalised over the spots reachable from the start, so E[D] is conditioned on the target being somewhere
reachable (``Plan.reachable_probability`` keeps the unconditioned mass).

Model. Each room is searched along one in-room tour of its spots (``order_spots``, straight lines, started
from the room's spot nearest the start along the travel model, or from the start in the start room); the
tour may be walked in either direction, its first spot being the entry and its last the exit. After the set
S of rooms, appending room j in direction o costs ``(1 - P(S)) * (d(exit, entry_jo) + len_jo) - W_jo``, with
``len`` the tour length and ``W`` the sum of its segments times the room mass found before each segment.
The remaining mass depends only on S, so a Held-Karp programme over (visited set, last room and direction)
is exact for this model: it is used up to ``exact_limit`` rooms of positive mass. Above it, the best of the
greedy, nearest-first, probability and greedy-with-tour-length orders is improved by local search (block
moves: or-opt, 2-opt reversals, direction flips, each scored exactly in O(1)) alternated with the optimal
directions for the order (a two-state Viterbi pass); it is never worse than any of its seeds.

Every order (the baselines of ``plan_search(order=...)``, a given order with ``plan_order``) uses the same tours
and the best directions for its room order (the same Viterbi pass), and appends the rooms of zero mass at the
end, nearest first, so every reachable room is covered. ``plan_orders`` plans several orders from one survey
of the building (tours and travel queries), for evaluations. In-room tours are exact up to
``EXHAUSTIVE_SPOTS`` spots; the rooms' tours of a building are solved together, batched.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ORDERS",
    "Plan",
    "RoomBelief",
    "Travel",
    "Waypoint",
    "expected_distance",
    "order_spots",
    "plan_order",
    "plan_orders",
    "plan_search",
    "room_spots",
]

Vec3 = tuple[float, float, float]
FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]

ORDERS = ("optimal", "probability", "nearest", "greedy", "random")
EXHAUSTIVE_SPOTS = 6  # in-room tours of at most this many spots are exact (every permutation is scored)
MAX_EXACT_LIMIT = 20  # the programme holds 2^n x 2n states
ZERO_MASS = 1e-12  # a spot holding at most this share of the room's mass is dropped by ``room_spots``


class Travel(Protocol):
    """Travel distances between (point, room id) pairs."""

    def distances(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> FloatArray:
        """``[len(sources), len(targets)]`` metres, ``inf`` where a target cannot be reached."""
        ...


@dataclass(frozen=True, eq=False)
class RoomBelief:
    """Where the target may be in one room: ``spots`` ``[k, 3]`` metres, ``spot_probability`` ``[k]`` (sums to 1)
    given the target is in the room, ``probability`` that it is (summed over rooms at most 1)."""

    room: str
    probability: float
    spots: FloatArray
    spot_probability: FloatArray


@dataclass(frozen=True)
class Waypoint:
    """One spot of the plan: ``distance`` metres from the start and ``found_probability``, both cumulative."""

    room: str
    position: Vec3
    distance: float
    found_probability: float


@dataclass(frozen=True)
class Plan:
    """Waypoints in visiting order and ``expected_distance`` (metres) until found, conditioned on the target
    being at a reachable spot (a mass of ``reachable_probability`` of the beliefs; with none, the plan's length).
    ``exact``: the room order is the optimum of the model. ``unreachable``: rooms left out (no finite travel)."""

    waypoints: tuple[Waypoint, ...]
    expected_distance: float
    room_order: tuple[str, ...]
    exact: bool
    unreachable: tuple[str, ...]
    reachable_probability: float


def expected_distance(waypoints: Sequence[Waypoint]) -> float:
    """``sum_k d(k-1, k) * (1 - found before k)`` metres, from the cumulative fields of ``waypoints``."""
    distance = np.array([0.0, *(w.distance for w in waypoints)])
    found = np.array([0.0, *(w.found_probability for w in waypoints)])
    return float(np.sum(np.diff(distance) * (1.0 - found[:-1])))


# --- spots in a room -------------------------------------------------------------------------------------------


def room_spots(
    bounds_min_xy: ArrayLike,
    bounds_max_xy: ArrayLike,
    z: float,
    cell_probability: ArrayLike,
    sensing_radius: float,
) -> tuple[FloatArray, FloatArray]:
    """Search spots ``[k, 3]`` covering the room box and their probabilities ``[k]`` (sum 1).

    A square lattice of spacing at most ``sqrt(2) * sensing_radius`` (one spot per lattice rectangle, at its
    centre), so every point of the box is within the radius of a spot. Grid cell ``[row, col]`` of
    ``cell_probability`` ``[rows, cols]``: row follows y, col follows x, origin at (x_min, y_min); its mass goes
    to the nearest spot. Spots without mass are dropped unless all are (then every spot is equally likely).
    """
    low = np.asarray(bounds_min_xy, np.float64)[:2]
    high = np.asarray(bounds_max_xy, np.float64)[:2]
    cells = np.asarray(cell_probability, np.float64)
    if cells.ndim != 2 or cells.size == 0 or not np.all(np.isfinite(cells)) or np.any(cells < 0):
        raise ValueError("cell_probability must be a non-empty 2-D grid of finite non-negative values")
    if not sensing_radius > 0 or np.any(high < low):
        raise ValueError("sensing_radius must be positive and bounds_max_xy >= bounds_min_xy")
    counts = np.maximum(1, np.ceil((high - low) / (np.sqrt(2.0) * sensing_radius) - 1e-9)).astype(np.intp)
    nx, ny = int(counts[0]), int(counts[1])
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


# --- visiting orders: the shared sequencing problem ------------------------------------------------------------


@dataclass(frozen=True)
class _Sequencing:
    """B independent problems: visit each of ``n`` items once, as one of its ``width`` states (tour directions);
    state s is item s // width and, for width 2, s ^ 1 is the same tour walked backwards. S = n * width.

    ``travel`` ``[B, S + 1, S]`` metres from the exit of state a (row S: the origin) to the entry of state b;
    ``length`` ``[B, S]`` in-room metres of a state's tour; ``bonus`` ``[B, S]`` its segments times the item's
    mass found before them; ``mass`` ``[B, n]``. Visiting the states s_1, s_2, ... costs
    ``sum_k (1 - mass before k) * (travel[s_k-1, s_k] + length[s_k]) - bonus[s_k]``.
    """

    width: int
    mass: FloatArray
    travel: FloatArray
    length: FloatArray
    bonus: FloatArray

    @property
    def states(self) -> int:
        """S, also the origin's row."""
        return int(self.length.shape[1])

    @cached_property
    def into(self) -> FloatArray:
        """``[B, S + 1, S + 1]`` travel plus the entered tour's length; column S is a free sink (the end)."""
        sink = np.zeros((*self.travel.shape[:2], 1))
        return np.concatenate([self.travel + self.length[:, None, :], sink], axis=2)

    @cached_property
    def flip(self) -> IndexArray:
        """``[S]`` the state walking the same tour backwards (itself for width 1)."""
        states = np.arange(self.states)
        return states ^ 1 if self.width == 2 else states

    @cached_property
    def state_mass(self) -> FloatArray:
        """``[B, S]`` the mass of each state's item."""
        return np.repeat(self.mass, self.width, axis=1)


def _take(table: FloatArray, index: IndexArray) -> FloatArray:
    """``table[b].flat[index[b]]`` for every problem b, in the shape of ``index``."""
    offsets = np.arange(len(table)).reshape(-1, *[1] * (index.ndim - 1)) * table[0].size
    return table.reshape(-1).take(index + offsets)


def _edges(seq: _Sequencing, before: IndexArray, states: IndexArray) -> FloatArray:
    """``into[b, before, states]`` for every problem b."""
    return _take(seq.into, before * (seq.states + 1) + states)


def _costs(seq: _Sequencing, orders: IndexArray) -> FloatArray:
    """Objective ``[B, m]`` of the state orders ``[B, m, n]``."""
    before = np.concatenate([np.full((*orders.shape[:2], 1), seq.states), orders[..., :-1]], axis=2)
    mass = _take(seq.state_mass, orders)
    survival = 1.0 - (np.cumsum(mass, axis=2) - mass)
    return np.sum(survival * _edges(seq, before, orders), axis=2) - np.sum(_take(seq.bonus, orders), axis=2)


def _cost(seq: _Sequencing, states: IndexArray) -> float:
    """Objective of one state order ``[n]`` of a single problem."""
    return float(_costs(seq, states[None, None, :])[0, 0]) if len(states) else 0.0


def _subset(seq: _Sequencing, items: IndexArray) -> tuple[_Sequencing, IndexArray]:
    """A single problem restricted to ``items``, and the map from its states to the states of ``seq``."""
    states = (items[:, None] * seq.width + np.arange(seq.width)).ravel()
    rows = np.append(states, seq.states)
    travel = seq.travel[:, rows][:, :, states]
    return _Sequencing(seq.width, seq.mass[:, items], travel, seq.length[:, states], seq.bonus[:, states]), states


def _items(states: IndexArray, width: int) -> IndexArray:
    """The item of each state."""
    return states // width


def _orient(seq: _Sequencing, items: IndexArray) -> IndexArray:
    """The best states (directions) of a single problem for the item order ``items``: a Viterbi pass."""
    items = np.asarray(items, np.intp)
    if seq.width == 1 or len(items) == 0:
        return items * seq.width
    states = items[:, None] * seq.width + np.arange(seq.width)  # [n, w]
    before = np.vstack([np.full(seq.width, seq.states), states[:-1]])
    survival = 1.0 - (np.cumsum(seq.mass[0, items]) - seq.mass[0, items])
    step = survival[:, None, None] * seq.into[0][before[:, :, None], states[:, None, :]] - seq.bonus[0][states][:, None]
    total = np.zeros(seq.width)
    back = np.empty((len(items), seq.width), np.intp)
    for k in range(len(items)):  # step[k, a, b]: from direction a of the previous room to direction b of this one
        options = total[:, None] + step[k]
        back[k] = np.argmin(options, axis=0)
        total = options[back[k], np.arange(seq.width)]
    picks = [int(np.argmin(total))]
    for k in range(len(items) - 1, 0, -1):
        picks.append(int(back[k, picks[-1]]))
    return states[np.arange(len(items)), picks[::-1]]


def _held_karp(seq: _Sequencing) -> IndexArray:
    """The optimal state order of a single problem: dynamic programming over (visited set, last state),
    O(n^2 w^2 2^n) time and O(n w 2^n) memory."""
    n, width, size = seq.mass.shape[1], seq.width, seq.states
    members = (np.arange(1 << n)[:, None] >> np.arange(n)) & 1
    survival = 1.0 - members @ seq.mass[0]
    into, bonus = seq.into[0, :size, :size].T.copy(), seq.bonus[0]  # into[to, from]
    best = np.full((1 << n, size), np.inf)
    parent = np.full((1 << n, size), -1, np.int8)
    for item in range(n):
        states = slice(item * width, (item + 1) * width)
        best[1 << item, states] = seq.into[0, size, states] - bonus[states]
    counts = members.sum(axis=1)
    by_count, bounds = np.argsort(counts, kind="stable"), np.cumsum(np.bincount(counts, minlength=n + 1))
    for count in range(2, n + 1):
        layer = by_count[bounds[count - 1] : bounds[count]]
        for item in range(n):
            visited = layer[(layer >> item) & 1 == 1]
            before = visited ^ (1 << item)
            states = slice(item * width, (item + 1) * width)
            step = best[before][:, None, :] + survival[before][:, None, None] * into[None, states, :]
            best[visited, states] = np.min(step, axis=2) - bonus[states]
            parent[visited, states] = np.argmin(step, axis=2)
    visited, state = (1 << n) - 1, int(np.argmin(best[-1]))
    out = [state]
    while parent[visited, state] >= 0:
        visited, state = visited ^ (1 << (state // width)), int(parent[visited, state])
        out.append(state)
    return np.array(out[::-1], np.intp)


Rule = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


def _nearest_rule(mass: FloatArray, travel: FloatArray, length: FloatArray) -> FloatArray:
    """Nearest entry first."""
    return -travel


def _greedy_rule(mass: FloatArray, travel: FloatArray, length: FloatArray) -> FloatArray:
    """Most mass per metre of travel."""
    return mass / np.maximum(travel, 1e-9)


def _greedy_tour_rule(mass: FloatArray, travel: FloatArray, length: FloatArray) -> FloatArray:
    """Most mass per metre of travel and tour."""
    return mass / np.maximum(travel + length, 1e-9)


def _grow(
    seq: _Sequencing,
    rule: Rule,
    allowed: NDArray[np.bool_] | None = None,
    after: IndexArray | None = None,
    steps: int | None = None,
) -> IndexArray:
    """State orders ``[B, steps]`` (default all n) built one state at a time by the highest ``rule`` score from
    the current exit (ties: the nearest): the items ``allowed`` ``[B, n]`` (default all) first, then the others
    nearest first; ``after`` ``[B]``: the states the orders continue from (default the origin)."""
    count, n = seq.mass.shape
    rows = np.arange(count)
    current = np.full(count, seq.states) if after is None else after
    first = np.ones((count, n), bool) if allowed is None else allowed
    penalty = np.repeat(np.where(first, 0.0, -1e300), seq.width, axis=1)  # the others tie: nearest first
    out = np.empty((count, n if steps is None else steps), np.intp)
    for step in range(out.shape[1]):
        travel = seq.travel[rows, current]
        key = rule(seq.state_mass, travel, seq.length) + penalty
        top = key == key.max(axis=1, keepdims=True)
        current = np.argmin(np.where(top, travel, np.inf), axis=1)
        out[:, step] = current
        item = current // seq.width * seq.width
        penalty[rows[:, None], item[:, None] + np.arange(seq.width)] = -np.inf
    return out


# --- local search: block moves scored in O(1) ----------------------------------------------------------------


@dataclass(frozen=True)
class _Moves:
    """Rewrites of the window ``[a, c)`` of an order as its blocks ``[u, v]`` (inclusive) in sequence, each
    walked as it is or reversed (backwards, directions flipped); one entry of ``a``, ``c``, ``u``, ``v`` per move."""

    a: IndexArray
    c: IndexArray
    blocks: tuple[tuple[IndexArray, IndexArray, bool], ...]


@dataclass(frozen=True)
class _MoveSet:
    """Families of moves and the window ``[start, stop)`` of every move of all of them, in order."""

    families: tuple[_Moves, ...]
    start: IndexArray
    stop: IndexArray


@lru_cache(maxsize=64)
def _moves(n: int, width: int) -> _MoveSet:
    """Reversals of every block (2-opt; one room alone flips its direction) and exchanges of two adjacent
    blocks, one at most 3 long and then optionally reversed (or-opt)."""
    start, end = np.triu_indices(n, 0 if width == 2 else 1)
    families = [_Moves(start, end + 1, ((start, end, True),))]
    a, b, c = np.meshgrid(np.arange(n), np.arange(n + 1), np.arange(n + 1), indexing="ij")
    valid = (a < b) & (b < c) & (np.minimum(b - a, c - b) <= 3)
    a, b, c = a[valid], b[valid], c[valid]
    families.append(_Moves(a, c, ((b, c - 1, False), (a, b - 1, False))))  # [a, b) and [b, c) swap places
    shortest = 3 - width  # reversing a single spot changes nothing; a single room flips its direction
    for first in (True, False):
        size = c - b if first else b - a
        pick = (size <= 3) & (size >= shortest)
        families.append(_Moves(a[pick], c[pick], ((b[pick], c[pick] - 1, first), (a[pick], b[pick] - 1, not first))))
    return _MoveSet(tuple(families), np.concatenate([f.a for f in families]), np.concatenate([f.c for f in families]))


def _prefix(values: FloatArray) -> FloatArray:
    """``[B, n + 1]`` sums of the first k values of every row."""
    return np.concatenate([np.zeros((len(values), 1)), np.cumsum(values, axis=1)], axis=1)


def _deltas(seq: _Sequencing, states: IndexArray, moves: _MoveSet) -> FloatArray:
    """The change ``[B, M]`` of the objective of every move applied to the state orders ``[B, n]``, from prefix
    sums of the edges, the survival and the reversed edges."""
    count, n = states.shape
    origin, sink = np.full((count, 1), seq.states), np.full((count, 1), seq.states)
    before, after = np.concatenate([origin, states], axis=1), np.concatenate([states, sink], axis=1)
    found = _prefix(_take(seq.state_mass, states))  # mass found before position k
    edge = _edges(seq, before[:, :-1], states)
    flipped = seq.flip[states]
    back = np.concatenate([np.zeros((count, 1)), _edges(seq, flipped[:, 1:], flipped[:, :-1])], axis=1)
    weighted, plain = _prefix((1.0 - found[:, :-1]) * edge), _prefix(edge)
    back_plain, back_weighted = _prefix(back), _prefix(found[:, :-1] * back)
    bonus_flip = _prefix(_take(seq.bonus, flipped) - _take(seq.bonus, states))
    out = []
    for move in moves.families:
        delta = weighted[:, move.a] - weighted[:, np.minimum(move.c + 1, n)]
        current, mass = before[:, move.a], found[:, move.a]
        for u, v, reverse in move.blocks:
            if reverse:
                delta += (1.0 - mass) * _edges(seq, current, flipped[:, v])
                delta += (1.0 - mass - found[:, v + 1]) * (back_plain[:, v + 1] - back_plain[:, u + 1])
                delta += back_weighted[:, v + 1] - back_weighted[:, u + 1] - bonus_flip[:, v + 1] + bonus_flip[:, u]
                current = flipped[:, u]
            else:
                delta += (1.0 - mass) * _edges(seq, current, states[:, u])
                delta += (
                    weighted[:, v + 1] - weighted[:, u + 1] + (found[:, u] - mass) * (plain[:, v + 1] - plain[:, u + 1])
                )
                current = states[:, v]
            mass = mass + found[:, v + 1] - found[:, u]
        out.append(delta + (1.0 - found[:, move.c]) * _edges(seq, current, after[:, move.c]))
    return np.concatenate(out, axis=1)


def _apply(flip: IndexArray, states: IndexArray, moves: _MoveSet, index: int) -> IndexArray:
    """The state order ``[n]`` rewritten by move ``index``."""
    for move in moves.families:
        if index < len(move.a):
            parts = [states[: move.a[index]]]
            for u, v, reverse in move.blocks:
                block = states[u[index] : v[index] + 1]
                parts.append(flip[block[::-1]] if reverse else block)
            return np.concatenate([*parts, states[move.c[index] :]])
        index -= len(move.a)
    raise IndexError(index)


def _disjoint(moves: _MoveSet, delta: FloatArray, tolerance: float, limit: int = 16) -> list[int]:
    """Up to ``limit`` improving moves with disjoint windows (their changes add up), best first."""
    best = np.argpartition(delta, limit)[:limit] if len(delta) > limit else np.arange(len(delta))
    chosen: list[int] = []
    for index in best[np.argsort(delta[best])]:
        if delta[index] > -tolerance:
            break
        a, c = moves.start[index], moves.stop[index]
        if all(c < moves.start[i] or moves.stop[i] < a for i in chosen):
            chosen.append(int(index))
    return chosen


def _improve(seq: _Sequencing, states: IndexArray) -> IndexArray:
    """Local search on the state orders ``[B, n]``: each round applies the best improving moves of disjoint
    windows, until no move lowers the objective."""
    if states.shape[1] < 2:
        return states
    moves = _moves(states.shape[1], seq.width)
    states = states.copy()
    cost = _costs(seq, states[:, None, :])[:, 0]
    active = np.ones(len(states), bool)
    while active.any():
        delta = _deltas(seq, states, moves)
        candidate = states.copy()
        for row in np.flatnonzero(active):
            for index in _disjoint(moves, delta[row], 1e-9 * (1.0 + abs(cost[row]))):
                candidate[row] = _apply(seq.flip, candidate[row], moves, index)
        candidate_cost = _costs(seq, candidate[:, None, :])[:, 0]
        better = active & (candidate_cost < cost - 1e-9 * (1.0 + np.abs(cost)))
        states[better], cost[better] = candidate[better], candidate_cost[better]
        active = better
    return states


# --- in-room tours -------------------------------------------------------------------------------------------


@lru_cache(maxsize=EXHAUSTIVE_SPOTS + 1)
def _permutations(k: int) -> IndexArray:
    """``[k!, k]`` every order of k spots."""
    return np.array(list(itertools.permutations(range(k))), np.intp).reshape(-1, k)


def _padded(entries: FloatArray, spot_sets: Sequence[FloatArray], weight_sets: Sequence[FloatArray]) -> _Sequencing:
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
    return _Sequencing(1, mass, travel, zeros, zeros)


def _exhaustive(seq: _Sequencing) -> IndexArray:
    """The optimal orders ``[B, n]`` of small in-room problems, scoring every permutation."""
    orders = _permutations(seq.states)
    costs = _costs(seq, np.broadcast_to(orders, (len(seq.mass), *orders.shape)))
    return orders[np.argmin(costs, axis=1)]


def _searched(seq: _Sequencing) -> IndexArray:
    """Orders ``[B, n]`` of in-room problems: the better of the greedy and nearest seeds, locally improved."""
    seeds = np.stack([_grow(seq, rule, allowed=seq.mass > 0) for rule in (_greedy_rule, _nearest_rule)], axis=1)
    best = np.argmin(_costs(seq, seeds), axis=1)
    return _improve(seq, seeds[np.arange(len(seeds)), best])


def _nearest_path(origin: FloatArray, points: FloatArray, left: list[int]) -> list[int]:
    """Indices ``left`` of ``points`` ``[k, 3]`` in nearest-neighbour order from ``origin``."""
    out: list[int] = []
    while left:
        pick = int(np.argmin(np.linalg.norm(points[left] - origin, axis=1)))
        out.append(left.pop(pick))
        origin = points[out[-1]]
    return out


def _tours(entries: FloatArray, spot_sets: Sequence[FloatArray], prob_sets: Sequence[FloatArray]) -> list[IndexArray]:
    """``order_spots`` of several rooms solved together: rooms of at most ``EXHAUSTIVE_SPOTS`` spots of positive
    probability exactly (batched by size), the others by one batched local search (padded to the largest)."""
    weight_sets = [p / p.sum() if p.sum() > 0 else np.zeros(len(p)) for p in prob_sets]
    positive = [np.flatnonzero(w > 0) for w in weight_sets]
    sizes = np.array([len(p) for p in positive])
    groups = [(np.flatnonzero(sizes == k), _exhaustive) for k in range(1, EXHAUSTIVE_SPOTS + 1)]
    groups.append((np.flatnonzero(sizes > EXHAUSTIVE_SPOTS), _searched))
    orders = [np.zeros(0, np.intp) for _ in spot_sets]
    for group, solve in groups:
        if len(group):
            rooms = group.tolist()
            spots = [spot_sets[r][positive[r]] for r in rooms]
            seq = _padded(entries[group], spots, [weight_sets[r][positive[r]] for r in rooms])
            for row, room in zip(solve(seq), rooms, strict=True):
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
    return _tours(np.asarray(entry, np.float64).reshape(1, 3), [points], [weights])[0]


# --- the building ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Survey:
    """The reachable rooms (in belief order) with their tours: ``tours[j]`` ``[k, 3]`` spots in tour order,
    ``masses[j]`` ``[k]`` normalised found mass, ``steps[j]`` ``[k, k]`` in-room travel; ``seq`` a single
    problem over the rooms, state 2j walking room j's tour forward and 2j + 1 backward."""

    rooms: tuple[str, ...]
    tours: tuple[FloatArray, ...]
    masses: tuple[FloatArray, ...]
    steps: tuple[FloatArray, ...]
    seq: _Sequencing
    unreachable: tuple[str, ...]
    reachable_probability: float


def _pairs(points: FloatArray, room: str) -> list[tuple[Vec3, str]]:
    """(point, room) pairs for the travel model."""
    return [((x, y, z), room) for x, y, z in np.asarray(points, np.float64).tolist()]


def _check(beliefs: Sequence[RoomBelief]) -> None:
    """Raise ValueError for repeated rooms or malformed beliefs."""
    rooms = [b.room for b in beliefs]
    if len(set(rooms)) != len(rooms):
        raise ValueError(f"each room may have one belief; repeated: {sorted({r for r in rooms if rooms.count(r) > 1})}")
    for b in beliefs:
        spots, probs = np.asarray(b.spots), np.asarray(b.spot_probability)
        if spots.ndim != 2 or spots.shape[1] != 3 or len(spots) == 0 or probs.shape != (len(spots),):
            raise ValueError(f"room {b.room!r}: spots must be [k, 3] (k >= 1) with spot_probability [k]")
        if not (b.probability >= 0 and np.all(probs >= 0) and np.all(np.isfinite(spots))):
            raise ValueError(f"room {b.room!r}: probabilities must be non-negative and spots finite")


def _tour_terms(steps: FloatArray, mass: FloatArray, order: IndexArray) -> tuple[float, float]:
    """(length, bonus) of walking a room's spots in ``order``."""
    segments = steps[order[:-1], order[1:]]
    return float(segments.sum()), float(np.sum(segments * np.cumsum(mass[order])[:-1]))


def _survey(start: Vec3, start_room: str, beliefs: Sequence[RoomBelief], travel: Travel) -> _Survey:
    """Reachability, tours and the room sequencing problem, from a few batched travel queries."""
    _check(beliefs)
    targets = [p for b in beliefs for p in _pairs(b.spots, b.room)]
    reach = np.asarray(travel.distances([(start, start_room)], targets), np.float64).reshape(-1)
    offsets = np.cumsum([0, *(len(b.spots) for b in beliefs)])
    kept: list[tuple[str, FloatArray, FloatArray, FloatArray]] = []  # room, spots, mass, distance from the start
    unreachable: list[str] = []
    for b, lo, hi in zip(beliefs, offsets[:-1], offsets[1:], strict=True):
        finite = np.isfinite(reach[lo:hi])
        probs = np.asarray(b.spot_probability, np.float64)
        share = probs / probs.sum() if probs.sum() > 0 else np.full(len(probs), 1.0 / len(probs))
        if finite.any():
            spots = np.asarray(b.spots, np.float64)[finite]
            kept.append((b.room, spots, float(b.probability) * share[finite], reach[lo:hi][finite]))
        else:
            unreachable.append(b.room)
    total = float(sum(mass.sum() for _, _, mass, _ in kept))
    scale = 1.0 / total if total > 0 else 1.0
    hints = [np.asarray(start) if room == start_room else spots[np.argmin(d)] for room, spots, _, d in kept]
    orders = _tours(np.array(hints).reshape(-1, 3), [k[1] for k in kept], [k[2] for k in kept])
    tours = [spots[order] for (_, spots, _, _), order in zip(kept, orders, strict=True)]
    masses = [mass[order] * scale for (_, _, mass, _), order in zip(kept, orders, strict=True)]
    toured = [p for t, k in zip(tours, kept, strict=True) for p in _pairs(t, k[0])]
    every = np.asarray(travel.distances(toured, toured)) if toured else np.zeros((0, 0))  # one batched query
    steps = [every[lo:hi, lo:hi] for lo, hi in itertools.pairwise(np.cumsum([0, *(len(t) for t in tours)]))]
    ends = [p for t, k in zip(tours, kept, strict=True) for p in _pairs(t[[0, -1]], k[0])]
    from_start = [d for (_, _, _, distance), order in zip(kept, orders, strict=True) for d in distance[order][[0, -1]]]
    between = np.asarray(travel.distances(ends, ends)) if ends else np.zeros((0, 0))
    state_travel = np.vstack([between[np.arange(len(ends)) ^ 1], np.asarray(from_start, np.float64)[None, :]])
    if not (np.all(np.isfinite(state_travel)) and all(np.all(np.isfinite(s)) for s in steps)):
        raise ValueError("travel: the rooms reachable from the start must be reachable from one another")
    terms = [
        _tour_terms(step, mass, order)
        for step, mass in zip(steps, masses, strict=True)
        for order in (np.arange(len(mass)), np.arange(len(mass))[::-1])
    ]
    length, bonus = (np.array([[t[i] for t in terms]], np.float64).reshape(1, -1) for i in (0, 1))
    room_mass = np.array([[m.sum() for m in masses]], np.float64).reshape(1, -1)
    seq = _Sequencing(2, room_mass, state_travel[None], length, bonus)
    rooms = tuple(k[0] for k in kept)
    return _Survey(rooms, tuple(tours), tuple(masses), tuple(steps), seq, tuple(unreachable), total)


_SEED_RULES: tuple[Rule, ...] = (_greedy_rule, _nearest_rule, _greedy_tour_rule)


def _heuristic(seq: _Sequencing, warm: IndexArray | None = None) -> IndexArray:
    """Local search from the best seed order (``warm``, the states of an earlier plan, when given; else the
    best of the seed rules), alternated with the best directions, until neither improves."""
    if warm is not None:
        states = warm
    else:
        seeds = [_orient(seq, _items(_grow(seq, rule)[0], 2)) for rule in _SEED_RULES]
        seeds.append(_orient(seq, np.argsort(-seq.mass[0], kind="stable")))
        states = min(seeds, key=lambda s: _cost(seq, s))
    while True:
        states = _improve(seq, states[None])[0]
        cost, oriented = _cost(seq, states), _orient(seq, _items(states, 2))
        if _cost(seq, oriented) > cost - 1e-9 * (1.0 + abs(cost)):
            return states
        states = oriented


def _room_order(
    seq: _Sequencing, order: str, exact_limit: int, seed: int, warm: IndexArray | None = None
) -> tuple[IndexArray, bool]:
    """Room states of a single problem by the method ``order`` (see ``ORDERS``), and whether they are exact
    (``warm``: the heuristic's start, see ``_heuristic``)."""
    if order == "optimal":
        if seq.mass.shape[1] <= exact_limit:
            return _held_karp(seq), True
        return _heuristic(seq, warm), False
    if order == "probability":
        items = np.argsort(-seq.mass[0], kind="stable")
    elif order in ("nearest", "greedy"):
        items = _items(_grow(seq, _nearest_rule if order == "nearest" else _greedy_rule)[0], 2)
    else:
        items = np.random.default_rng(seed).permutation(seq.mass.shape[1])
    return _orient(seq, items), False


def _finish(survey: _Survey, states: IndexArray, exact: bool) -> Plan:
    """The plan of the room states, with the rooms they miss appended nearest first (those of positive mass
    before the others)."""
    missing = np.setdiff1d(np.arange(len(survey.rooms)), _items(states, 2))
    for rest in (missing[survey.seq.mass[0, missing] > 0], missing[survey.seq.mass[0, missing] <= 0]):
        if len(rest):
            allowed = np.isin(np.arange(len(survey.rooms)), rest)[None]
            after = states[-1:] if len(states) else None
            states = np.concatenate([states, _grow(survey.seq, _nearest_rule, allowed, after, len(rest))[0]])
    rooms, points, legs, masses = [], [], [], []
    current = survey.seq.states
    for state in states.tolist():
        room, backward = divmod(state, 2)
        order = np.arange(len(survey.tours[room]))[:: -1 if backward else 1]
        rooms.extend([survey.rooms[room]] * len(order))
        points.append(survey.tours[room][order])
        legs.extend([survey.seq.travel[0, current, state], *survey.steps[room][order[:-1], order[1:]]])
        masses.append(survey.masses[room][order])
        current = state
    distance = np.cumsum(legs).tolist()
    found = np.minimum(np.cumsum(np.concatenate([np.zeros(0), *masses])), 1.0).tolist()
    where = np.concatenate([np.zeros((0, 3)), *points]).tolist()
    waypoints = [Waypoint(r, (x, y, z), d, f) for r, (x, y, z), d, f in zip(rooms, where, distance, found, strict=True)]
    return Plan(
        waypoints=tuple(waypoints),
        expected_distance=expected_distance(waypoints),
        room_order=tuple(survey.rooms[int(s) // 2] for s in states),
        exact=exact,
        unreachable=survey.unreachable,
        reachable_probability=survey.reachable_probability,
    )


def _vec3(point: ArrayLike) -> Vec3:
    """A point as three floats."""
    x, y, z = (float(v) for v in np.asarray(point, np.float64).reshape(3))
    return (x, y, z)


def plan_orders(
    start: ArrayLike,
    start_room: str,
    beliefs: Sequence[RoomBelief],
    travel: Travel,
    orders: Sequence[str] = ORDERS,
    exact_limit: int = 15,
    seed: int = 0,
) -> dict[str, Plan]:
    """``plan_search`` for each of ``orders``, sharing the tours and travel queries."""
    if unknown := [o for o in orders if o not in ORDERS]:
        raise ValueError(f"orders must be among {ORDERS}, not {unknown}")
    if not 0 <= exact_limit <= MAX_EXACT_LIMIT:
        raise ValueError(f"exact_limit must be in [0, {MAX_EXACT_LIMIT}], not {exact_limit}")
    survey = _survey(_vec3(start), start_room, beliefs, travel)
    positive = np.flatnonzero(survey.seq.mass[0] > 0)
    if len(positive) == 0:
        return {order: _finish(survey, np.zeros(0, np.intp), exact=True) for order in orders}
    sub, states = _subset(survey.seq, positive)
    plans = {}
    for order in orders:
        picked, exact = _room_order(sub, order, exact_limit, seed)
        plans[order] = _finish(survey, states[picked], exact)
    return plans


def _rescaled(survey: _Survey, room_mass: FloatArray) -> _Survey:
    """The survey with room j's found mass set to ``room_mass[j]`` (normalised), the tours unchanged: the
    bonus is linear in a room's mass, and the in-room orders do not depend on its scale."""
    old = survey.seq.mass[0]
    total = float(room_mass.sum())
    new = room_mass / total if total > 0 else old
    factor = np.divide(new, old, out=np.zeros_like(old), where=old > 0)
    seq = replace(survey.seq, mass=(old * factor)[None], bonus=survey.seq.bonus * np.repeat(factor, 2)[None])
    return replace(survey, masses=tuple(m * f for m, f in zip(survey.masses, factor, strict=True)), seq=seq)


def _ordered(
    survey: _Survey, order: str, exact_limit: int, seed: int, warm: IndexArray | None = None
) -> tuple[Plan, IndexArray]:
    """The plan by ``order`` and its room states ``[rooms of positive mass]`` (``warm``: the states of an
    earlier plan of the same survey, the heuristic's start where it covers every room of positive mass)."""
    positive = np.flatnonzero(survey.seq.mass[0] > 0)
    if len(positive) == 0:
        return _finish(survey, np.zeros(0, np.intp), exact=True), np.zeros(0, np.intp)
    sub, states = _subset(survey.seq, positive)
    position = {int(state): i for i, state in enumerate(states)}
    kept = [] if warm is None else [position[int(s)] for s in warm if int(s) in position]
    start = np.array(kept, np.intp) if len(kept) == len(positive) else None
    picked, exact = _room_order(sub, order, exact_limit, seed, start)
    return _finish(survey, states[picked], exact), states[picked]


def plan_independent(
    start: ArrayLike,
    start_room: str,
    beliefs: Sequence[RoomBelief],
    travel: Travel,
    order: str = "optimal",
    exact_limit: int = 15,
    seed: int = 0,
    rounds: int = 2,
) -> Plan:
    """``plan_search`` for rooms that hold the target independently, each with ``probability`` q_r (several
    rooms may hold one: chairs, plants, sinks). The masses the planner sums are those of "found first here"
    along the previous round's order, ``q_r * prod(1 - q_j)`` over the rooms j before r; round 1 takes q
    (a single object). Tours and travel are computed once; each round re-plans on the rescaled masses (above
    ``exact_limit`` rooms, the local search starts from the previous round's order: on Benevolence, the
    validation building above the limit, fresh seeds as well changed no distance, and they cost 11 ms of the
    50-room benchmark's 60).
    Two rounds by default: on the 50-room benchmark the second cuts E[D] from 254 to 174 m, a third
    changes nothing."""
    if order not in ORDERS or not 0 <= exact_limit <= MAX_EXACT_LIMIT or rounds < 1:
        raise ValueError(f"order must be in {ORDERS}, exact_limit in [0, {MAX_EXACT_LIMIT}], rounds >= 1")
    survey = _survey(_vec3(start), start_room, beliefs, travel)
    presence = {b.room: min(max(float(b.probability), 0.0), 1.0) for b in beliefs}
    q = np.array([presence[room] for room in survey.rooms], np.float64)
    plan, states = _ordered(survey, order, exact_limit, seed)
    for _round in range(rounds - 1):
        index = {room: i for i, room in enumerate(survey.rooms)}
        weights, survival = np.zeros(len(q)), 1.0
        for room in plan.room_order:
            weights[index[room]] = survival * q[index[room]]
            survival *= 1.0 - q[index[room]]
        plan, states = _ordered(_rescaled(survey, weights), order, exact_limit, seed, warm=states)
    return plan


def plan_search(
    start: ArrayLike,
    start_room: str,
    beliefs: Sequence[RoomBelief],
    travel: Travel,
    exact_limit: int = 15,
    order: str = "optimal",
    seed: int = 0,
) -> Plan:
    """A search plan from ``start`` (metres, in ``start_room``) over every reachable room of ``beliefs``.

    ``order``: "optimal" (exact up to ``exact_limit`` rooms of positive mass, at most 20; local search above),
    or a baseline room order: "probability" (decreasing), "nearest" (nearest unvisited next), "greedy" (most
    probability per metre next) or "random" (seeded by ``seed``). See the module docstring for the model.
    """
    return plan_orders(start, start_room, beliefs, travel, (order,), exact_limit, seed)[order]


def plan_order(
    start: ArrayLike, start_room: str, beliefs: Sequence[RoomBelief], travel: Travel, rooms: Sequence[str]
) -> Plan:
    """The plan visiting ``rooms`` in the given order (unreachable ones skipped, unlisted ones appended nearest
    first, those of positive mass before the others), with the same tours and the best directions: scores any
    room order, e.g. a language model's."""
    unknown = set(rooms) - {b.room for b in beliefs}
    if unknown or len(set(rooms)) != len(rooms):
        raise ValueError(f"rooms must be distinct rooms of the beliefs; unknown: {sorted(unknown)}")
    survey = _survey(_vec3(start), start_room, beliefs, travel)
    index = {room: i for i, room in enumerate(survey.rooms)}
    items = np.array([index[r] for r in rooms if r in index], np.intp)
    return _finish(survey, _orient(survey.seq, items), exact=False)
