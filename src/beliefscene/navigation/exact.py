"""The exact room order: a Held-Karp programme over (visited set, last state), and what it costs.

The mass left after a set S of rooms depends only on S, so dynamic programming over (S, last room and
direction) is exact for the planner's model (``navigation.planner``): O(n^2 w^2 2^n) time, O(n w 2^n)
memory. ``exact_ms`` predicts its time from that count, so the planner can choose it only where it fits a
time budget (one core's CPU time, measured on the project's shared machine, 2026-12: 10 rooms 2.2 ms, 12 in
8.3 ms, 13 in 17 ms, 14 in 36 ms, 15 in 100 ms).
"""

from __future__ import annotations

import numpy as np

from beliefscene.navigation.sequencing import IndexArray, Sequencing

__all__ = ["EXACT_ROOMS_MAX", "exact_fits", "exact_ms", "held_karp"]

EXACT_ROOMS_MAX = 18
"""The programme is never run on more rooms than this (2^18 x 36 states: about 85 MB), whatever the budget."""
MS_PER_STATE_STEP = 3.2e-6
"""Predicted milliseconds per (visited set, state, previous state) step of the programme (fit of n = 10-15)."""
MS_PER_LAYER = 0.005
"""Predicted milliseconds of fixed work per (set size, item) pair (the Python loop)."""


def exact_ms(items: int, width: int = 2) -> float:
    """Predicted milliseconds of ``held_karp`` on ``items`` items of ``width`` states each."""
    return MS_PER_LAYER * items**2 + MS_PER_STATE_STEP * (items * width) ** 2 * 2.0**items


def exact_fits(items: int, budget_ms: float, runs: int = 1, width: int = 2) -> bool:
    """Whether ``runs`` exact programmes on ``items`` items fit ``budget_ms`` (and the size cap)."""
    return items <= EXACT_ROOMS_MAX and runs * exact_ms(items, width) <= budget_ms


def held_karp(seq: Sequencing) -> IndexArray:
    """The optimal state order of a single problem: dynamic programming over (visited set, last state),
    O(n^2 w^2 2^n) time and O(n w 2^n) memory."""
    n, width, size = seq.mass.shape[1], seq.width, seq.states
    if n > EXACT_ROOMS_MAX:
        raise ValueError(f"the exact programme takes at most {EXACT_ROOMS_MAX} items, not {n}")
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
