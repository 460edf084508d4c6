"""The sequencing problem shared by the room order and the in-room tours, its objective and simple orders.

B independent problems: visit each of ``n`` items once, as one of its ``width`` states (tour directions);
the objective of a state order is the expected distance until found (``Sequencing``). Orders are built
here by one-step rules (``grow``) and given their best directions (``orient``); the exact programme is in
``navigation.exact``, the local search in ``navigation.local``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FloatArray",
    "IndexArray",
    "Rule",
    "Sequencing",
    "cost",
    "costs",
    "edges",
    "greedy_rule",
    "greedy_tour_rule",
    "grow",
    "items_of",
    "nearest_rule",
    "orient",
    "subset",
    "take",
]

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]


@dataclass(frozen=True)
class Sequencing:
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
        return np.ascontiguousarray(np.concatenate([self.travel + self.length[:, None, :], sink], axis=2))

    @cached_property
    def flip(self) -> IndexArray:
        """``[S]`` the state walking the same tour backwards (itself for width 1)."""
        states = np.arange(self.states)
        return states ^ 1 if self.width == 2 else states

    @cached_property
    def state_mass(self) -> FloatArray:
        """``[B, S]`` the mass of each state's item."""
        return np.repeat(self.mass, self.width, axis=1)


def take(table: FloatArray, index: IndexArray) -> FloatArray:
    """``table[b].flat[index[b]]`` for every problem b, in the shape of ``index``."""
    offsets = np.arange(len(table)).reshape(-1, *[1] * (index.ndim - 1)) * table[0].size
    return table.reshape(-1).take(index + offsets)


def edges(seq: Sequencing, before: IndexArray, states: IndexArray) -> FloatArray:
    """``into[b, before, states]`` for every problem b."""
    return take(seq.into, before * (seq.states + 1) + states)


def costs(seq: Sequencing, orders: IndexArray) -> FloatArray:
    """Objective ``[B, m]`` of the state orders ``[B, m, n]``."""
    before = np.concatenate([np.full((*orders.shape[:2], 1), seq.states), orders[..., :-1]], axis=2)
    mass = take(seq.state_mass, orders)
    survival = 1.0 - (np.cumsum(mass, axis=2) - mass)
    return np.sum(survival * edges(seq, before, orders), axis=2) - np.sum(take(seq.bonus, orders), axis=2)


def cost(seq: Sequencing, states: IndexArray) -> float:
    """Objective of one state order ``[n]`` of a single problem."""
    return float(costs(seq, states[None, None, :])[0, 0]) if len(states) else 0.0


def subset(seq: Sequencing, items: IndexArray) -> tuple[Sequencing, IndexArray]:
    """A single problem restricted to ``items``, and the map from its states to the states of ``seq``."""
    states = (items[:, None] * seq.width + np.arange(seq.width)).ravel()
    rows = np.append(states, seq.states)
    travel = np.ascontiguousarray(seq.travel[:, rows][:, :, states])
    return Sequencing(seq.width, seq.mass[:, items], travel, seq.length[:, states], seq.bonus[:, states]), states


def items_of(states: IndexArray, width: int) -> IndexArray:
    """The item of each state."""
    return states // width


def orient(seq: Sequencing, items: IndexArray) -> IndexArray:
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


Rule = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


def nearest_rule(mass: FloatArray, travel: FloatArray, length: FloatArray) -> FloatArray:
    """Nearest entry first."""
    return -travel


def greedy_rule(mass: FloatArray, travel: FloatArray, length: FloatArray) -> FloatArray:
    """Most mass per metre of travel."""
    return mass / np.maximum(travel, 1e-9)


def greedy_tour_rule(mass: FloatArray, travel: FloatArray, length: FloatArray) -> FloatArray:
    """Most mass per metre of travel and tour."""
    return mass / np.maximum(travel + length, 1e-9)


def grow(
    seq: Sequencing,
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
