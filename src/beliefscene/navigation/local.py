"""Local search on state orders: block moves scored in O(1) each from prefix sums, applied until none improves.

Moves (``moves``): reversals of a block (2-opt; one room alone flips its direction) and exchanges of two
adjacent blocks, one at most 3 long and then optionally reversed (or-opt). Every move rewrites a window of
at most ``MOVE_WINDOW`` positions (fewer for long orders: ``window``), so there are O(n * window) of them
(all of them up to ``MOVE_WINDOW`` items), and memory grows linearly with the order. ``heuristic`` starts
from the best of the seed orders and alternates the local search with the best directions for the order; it
is never worse than its seeds.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from beliefscene.navigation.sequencing import (
    FloatArray,
    IndexArray,
    Rule,
    Sequencing,
    cost,
    costs,
    edges,
    greedy_rule,
    greedy_tour_rule,
    grow,
    items_of,
    nearest_rule,
    orient,
    take,
)

__all__ = ["MOVE_WINDOW", "MoveSet", "Moves", "apply_move", "deltas", "heuristic", "improve", "moves", "window"]

MOVE_WINDOW = 48
"""The longest window (positions) a move rewrites: every move of orders up to this long is tried."""
MOVES_PER_ROUND = 40_000
"""Longer orders get shorter windows (down to ``MIN_WINDOW``), about this many moves scored per round."""
MIN_WINDOW = 8
DISJOINT_MOVES = 16
"""At least this many improving moves of disjoint windows are applied per round (and n / 4 for long orders)."""


@dataclass(frozen=True)
class Moves:
    """Rewrites of the window ``[a, c)`` of an order as its blocks ``[u, v]`` (inclusive) in sequence, each
    walked as it is or reversed (backwards, directions flipped); one entry of ``a``, ``c``, ``u``, ``v`` per move."""

    a: IndexArray
    c: IndexArray
    blocks: tuple[tuple[IndexArray, IndexArray, bool], ...]


@dataclass(frozen=True)
class MoveSet:
    """Families of moves and the window ``[start, stop)`` of every move of all of them, in order."""

    families: tuple[Moves, ...]
    start: IndexArray
    stop: IndexArray


def _exchanges(n: int, window: int) -> tuple[IndexArray, IndexArray, IndexArray]:
    """``(a, b, c)`` of every exchange of ``[a, b)`` and ``[b, c)`` with c - a <= ``window`` and one block at
    most 3 long."""
    first, second = np.meshgrid(np.arange(1, window), np.arange(1, window), indexing="ij")
    pick = (first + second <= window) & (np.minimum(first, second) <= 3)
    first, second = first[pick], second[pick]
    a = np.arange(n)[:, None]
    valid = a + first[None] + second[None] <= n  # [n, pairs]
    rows, cols = np.nonzero(valid)
    a = rows.astype(np.intp)
    b = a + first[cols]
    return a, b, b + second[cols]


@lru_cache(maxsize=64)
def moves(n: int, width: int, window: int = MOVE_WINDOW) -> MoveSet:
    """Reversals of every block of at most ``window`` (2-opt; one room alone flips its direction) and exchanges
    of two adjacent blocks within ``window``, one at most 3 long and then optionally reversed (or-opt)."""
    start, end = np.triu_indices(n, 0 if width == 2 else 1)
    short = end - start < window
    start, end = start[short], end[short]
    families = [Moves(start, end + 1, ((start, end, True),))]
    a, b, c = _exchanges(n, window)
    families.append(Moves(a, c, ((b, c - 1, False), (a, b - 1, False))))  # [a, b) and [b, c) swap places
    shortest = 3 - width  # reversing a single spot changes nothing; a single room flips its direction
    for first in (True, False):
        size = c - b if first else b - a
        pick = (size <= 3) & (size >= shortest)
        families.append(Moves(a[pick], c[pick], ((b[pick], c[pick] - 1, first), (a[pick], b[pick] - 1, not first))))
    return MoveSet(tuple(families), np.concatenate([f.a for f in families]), np.concatenate([f.c for f in families]))


def window(n: int) -> int:
    """The move window for orders of ``n`` items: ``MOVE_WINDOW``, shortened so that about
    ``MOVES_PER_ROUND`` moves are scored per round (13 per item and window position), at least ``MIN_WINDOW``."""
    return int(np.clip(MOVES_PER_ROUND // (13 * max(n, 1)), MIN_WINDOW, MOVE_WINDOW))


def _prefix(values: FloatArray) -> FloatArray:
    """``[B, n + 1]`` sums of the first k values of every row."""
    return np.concatenate([np.zeros((len(values), 1)), np.cumsum(values, axis=1)], axis=1)


def deltas(seq: Sequencing, states: IndexArray, moveset: MoveSet) -> FloatArray:
    """The change ``[B, M]`` of the objective of every move applied to the state orders ``[B, n]``, from prefix
    sums of the edges, the survival and the reversed edges."""
    count, n = states.shape
    origin, sink = np.full((count, 1), seq.states), np.full((count, 1), seq.states)
    before, after = np.concatenate([origin, states], axis=1), np.concatenate([states, sink], axis=1)
    found = _prefix(take(seq.state_mass, states))  # mass found before position k
    edge = edges(seq, before[:, :-1], states)
    flipped = seq.flip[states]
    back = np.concatenate([np.zeros((count, 1)), edges(seq, flipped[:, 1:], flipped[:, :-1])], axis=1)
    weighted, plain = _prefix((1.0 - found[:, :-1]) * edge), _prefix(edge)
    back_plain, back_weighted = _prefix(back), _prefix(found[:, :-1] * back)
    bonus_flip = _prefix(take(seq.bonus, flipped) - take(seq.bonus, states))
    out = []
    for move in moveset.families:
        delta = weighted[:, move.a] - weighted[:, np.minimum(move.c + 1, n)]
        current, mass = before[:, move.a], found[:, move.a]
        for u, v, reverse in move.blocks:
            if reverse:
                delta += (1.0 - mass) * edges(seq, current, flipped[:, v])
                delta += (1.0 - mass - found[:, v + 1]) * (back_plain[:, v + 1] - back_plain[:, u + 1])
                delta += back_weighted[:, v + 1] - back_weighted[:, u + 1] - bonus_flip[:, v + 1] + bonus_flip[:, u]
                current = flipped[:, u]
            else:
                delta += (1.0 - mass) * edges(seq, current, states[:, u])
                delta += (
                    weighted[:, v + 1] - weighted[:, u + 1] + (found[:, u] - mass) * (plain[:, v + 1] - plain[:, u + 1])
                )
                current = states[:, v]
            mass = mass + found[:, v + 1] - found[:, u]
        out.append(delta + (1.0 - found[:, move.c]) * edges(seq, current, after[:, move.c]))
    return np.concatenate(out, axis=1)


def apply_move(flip: IndexArray, states: IndexArray, moveset: MoveSet, index: int) -> IndexArray:
    """The state order ``[n]`` rewritten by move ``index``."""
    for move in moveset.families:
        if index < len(move.a):
            parts = [states[: move.a[index]]]
            for u, v, reverse in move.blocks:
                block = states[u[index] : v[index] + 1]
                parts.append(flip[block[::-1]] if reverse else block)
            return np.concatenate([*parts, states[move.c[index] :]])
        index -= len(move.a)
    raise IndexError(index)


def _disjoint(moveset: MoveSet, delta: FloatArray, tolerance: float, limit: int) -> list[int]:
    """Up to ``limit`` improving moves with disjoint windows (their changes add up), best first."""
    best = np.argpartition(delta, limit)[:limit] if len(delta) > limit else np.arange(len(delta))
    chosen: list[int] = []
    for index in best[np.argsort(delta[best])]:
        if delta[index] > -tolerance:
            break
        a, c = moveset.start[index], moveset.stop[index]
        if all(c < moveset.start[i] or moveset.stop[i] < a for i in chosen):
            chosen.append(int(index))
    return chosen


def improve(seq: Sequencing, states: IndexArray) -> IndexArray:
    """Local search on the state orders ``[B, n]``: each round applies the best improving moves of disjoint
    windows, until no move lowers the objective."""
    if states.shape[1] < 2:
        return states
    moveset = moves(states.shape[1], seq.width, window(states.shape[1]))
    limit = max(DISJOINT_MOVES, states.shape[1] // 4)
    states = states.copy()
    cost_now = costs(seq, states[:, None, :])[:, 0]
    active = np.ones(len(states), bool)
    while active.any():
        delta = deltas(seq, states, moveset)
        candidate = states.copy()
        for row in np.flatnonzero(active):
            for index in _disjoint(moveset, delta[row], 1e-9 * (1.0 + abs(cost_now[row])), limit):
                candidate[row] = apply_move(seq.flip, candidate[row], moveset, index)
        candidate_cost = costs(seq, candidate[:, None, :])[:, 0]
        better = active & (candidate_cost < cost_now - 1e-9 * (1.0 + np.abs(cost_now)))
        states[better], cost_now[better] = candidate[better], candidate_cost[better]
        active = better
    return states


SEED_RULES: tuple[Rule, ...] = (greedy_rule, nearest_rule, greedy_tour_rule)
"""The one-step rules whose orders seed the local search (with the order by probability)."""


def heuristic(seq: Sequencing, warm: IndexArray | None = None) -> IndexArray:
    """Local search from the best seed order (``warm``, the states of an earlier plan, when given; else the
    best of the seed rules and the order by probability), alternated with the best directions, until neither
    improves."""
    if warm is not None:
        states = warm
    else:
        seeds = [orient(seq, items_of(grow(seq, rule)[0], 2)) for rule in SEED_RULES]
        seeds.append(orient(seq, np.argsort(-seq.mass[0], kind="stable")))
        states = min(seeds, key=lambda s: cost(seq, s))
    while True:
        states = improve(seq, states[None])[0]
        now, oriented = cost(seq, states), orient(seq, items_of(states, 2))
        if cost(seq, oriented) > now - 1e-9 * (1.0 + abs(now)):
            return states
        states = oriented
