"""Search planner: the order of rooms and spots that minimises the expected distance until the target is found.

Objective (``SEARCH.md``): the plan visits spots k = 1, 2, ... where the target is found with mass p_k,
after travel d(k-1, k) along the travel model; ``E[D] = sum_k d(k-1, k) * (1 - sum_{j<k} p_j)``. The masses
are normalised over the spots reachable from the start, so E[D] is conditioned on the target being somewhere
reachable (``Plan.reachable_probability`` keeps the unconditioned mass).

Model. Each room is searched along one in-room tour of its spots (``spots.tours``, straight lines, started
from the room's spot nearest the start along the travel model, or from the start in the start room); the
tour may be walked in either direction, its first spot being the entry and its last the exit. After the set
S of rooms, appending room j in direction o costs ``(1 - P(S)) * (d(exit, entry_jo) + len_jo) - W_jo``, with
``len`` the tour length and ``W`` the sum of its segments times the room mass found before each segment.

Anytime. The remaining mass depends only on S, so a Held-Karp programme (``navigation.exact``) is exact for
this model; it is used where its predicted time fits ``time_budget_ms`` (default ``TIME_BUDGET_MS``).
Otherwise the best of the greedy, nearest-first, probability and greedy-with-tour-length orders is improved
by local search (``navigation.local``) alternated with the optimal directions (a Viterbi pass); it is never
worse than any of its seeds. ``Plan.method`` says which ("exact" or "local"; a baseline's name otherwise).

Every order (the baselines of ``plan_rooms(order=...)``, a given order with ``plan_order``) uses the same
tours and the best directions for its room order, and appends the rooms of zero mass at the end, nearest
first, so every reachable room is covered. ``plan_orders`` plans several orders from one survey of the
building (tours and travel queries), for evaluations.

Scale. The room problem holds the travel between the tour ends of at most ``DENSE_ROOMS`` rooms (the most
probable ones); the others are swept after them, nearest first (a k-d tree on their entries), with one
travel query per leg (``Travel.legs``). No array grows with the square of the building beyond that.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from beliefscene.navigation.exact import EXACT_ROOMS_MAX, exact_fits, held_karp
from beliefscene.navigation.local import heuristic
from beliefscene.navigation.sequencing import (
    FloatArray,
    IndexArray,
    Sequencing,
    greedy_rule,
    grow,
    items_of,
    nearest_rule,
    orient,
    subset,
)
from beliefscene.navigation.spots import tours

__all__ = [
    "DENSE_ROOMS",
    "ORDERS",
    "TIME_BUDGET_MS",
    "Plan",
    "RoomBelief",
    "Travel",
    "Waypoint",
    "expected_distance",
    "plan_independent",
    "plan_order",
    "plan_orders",
    "plan_rooms",
]

Vec3 = tuple[float, float, float]

ORDERS = ("optimal", "probability", "nearest", "greedy", "random")
TIME_BUDGET_MS = 50.0
"""Default planning budget: the exact programme runs where its predicted time fits (``exact.exact_fits``:
up to 13 rooms of positive mass for the two rounds of ``plan_independent``), local search otherwise."""
DENSE_ROOMS = 150
"""The room problem holds at most this many rooms (the most probable); the rest are swept after them."""


class Travel(Protocol):
    """Travel distances between (point, room id) pairs."""

    def distances(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> FloatArray:
        """``[len(sources), len(targets)]`` metres, ``inf`` where a target cannot be reached."""
        ...

    def legs(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> FloatArray:
        """``[n]`` metres from each source to the target beside it (``inf`` where unreachable)."""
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
    ``exact``: the room order is the optimum of the model. ``unreachable``: rooms left out (no finite travel).
    ``method``: "exact", "local" (local search), or the baseline order that made it; ``time_budget_ms`` the
    budget it was planned under, ``planning_ms`` the time the order took (tours and travel included)."""

    waypoints: tuple[Waypoint, ...]
    expected_distance: float
    room_order: tuple[str, ...]
    exact: bool
    unreachable: tuple[str, ...]
    reachable_probability: float
    method: str = "exact"
    time_budget_ms: float = TIME_BUDGET_MS
    planning_ms: float = 0.0


def expected_distance(waypoints: Sequence[Waypoint]) -> float:
    """``sum_k d(k-1, k) * (1 - found before k)`` metres, from the cumulative fields of ``waypoints``."""
    distance = np.array([0.0, *(w.distance for w in waypoints)])
    found = np.array([0.0, *(w.found_probability for w in waypoints)])
    return float(np.sum(np.diff(distance) * (1.0 - found[:-1])))


# --- the building ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Survey:
    """The reachable rooms (in belief order) with their tours: ``tours[j]`` ``[k, 3]`` spots in tour order,
    ``masses[j]`` ``[k]`` normalised found mass, ``steps[j]`` ``[k, k]`` in-room travel; ``seq`` a single
    problem over the rooms ``core`` (indices into ``rooms``), state 2i walking room core[i]'s tour forward and
    2i + 1 backward; the other rooms are swept after the core."""

    rooms: tuple[str, ...]
    tours: tuple[FloatArray, ...]
    masses: tuple[FloatArray, ...]
    steps: tuple[FloatArray, ...]
    core: IndexArray
    seq: Sequencing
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


def _core(room_mass: FloatArray, reach: FloatArray, first: IndexArray) -> IndexArray:
    """The rooms of the sequencing problem: all of them up to ``DENSE_ROOMS``, else ``first`` and then the
    rooms of most mass (ties: nearest to the start), in room order."""
    if len(room_mass) <= DENSE_ROOMS:
        return np.arange(len(room_mass))
    ranked = np.lexsort((reach, -room_mass))
    picked = list(dict.fromkeys([*first.tolist(), *ranked.tolist()]))[: max(DENSE_ROOMS, len(first))]
    return np.sort(np.array(picked, np.intp))


def _survey(
    start: Vec3, start_room: str, beliefs: Sequence[RoomBelief], travel: Travel, first: Sequence[str] = ()
) -> _Survey:
    """Reachability, tours and the room sequencing problem (over the core rooms, ``first`` among them), from
    batched travel queries."""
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
    orders = tours(np.array(hints).reshape(-1, 3), [k[1] for k in kept], [k[2] for k in kept])
    tour_spots = [spots[order] for (_, spots, _, _), order in zip(kept, orders, strict=True)]
    masses = [mass[order] * scale for (_, _, mass, _), order in zip(kept, orders, strict=True)]
    steps = [
        np.asarray(travel.distances(_pairs(t, k[0]), _pairs(t, k[0]))) for t, k in zip(tour_spots, kept, strict=True)
    ]
    room_mass = np.array([m.sum() for m in masses], np.float64)
    near = np.array([d.min() for _, _, _, d in kept], np.float64)
    index = {k[0]: j for j, k in enumerate(kept)}
    core = _core(room_mass, near, np.array([index[r] for r in first if r in index], np.intp))
    ends = [p for j in core.tolist() for p in _pairs(tour_spots[j][[0, -1]], kept[j][0])]
    from_start = [d for j in core.tolist() for d in kept[j][3][orders[j]][[0, -1]]]
    between = np.asarray(travel.distances(ends, ends)) if ends else np.zeros((0, 0))
    state_travel = np.vstack([between[np.arange(len(ends)) ^ 1], np.asarray(from_start, np.float64)[None, :]])
    if not (np.all(np.isfinite(state_travel)) and all(np.all(np.isfinite(s)) for s in steps)):
        raise ValueError("travel: the rooms reachable from the start must be reachable from one another")
    terms = [
        _tour_terms(steps[j], masses[j], order)
        for j in core.tolist()
        for order in (np.arange(len(masses[j])), np.arange(len(masses[j]))[::-1])
    ]
    length, bonus = (np.array([[t[i] for t in terms]], np.float64).reshape(1, -1) for i in (0, 1))
    seq = Sequencing(2, room_mass[core][None], state_travel[None], length, bonus)
    rooms = tuple(k[0] for k in kept)
    return _Survey(rooms, tuple(tour_spots), tuple(masses), tuple(steps), core, seq, tuple(unreachable), total)


def _sweep(survey: _Survey, rooms: IndexArray, here: FloatArray) -> list[tuple[int, bool]]:
    """``rooms`` (indices) in nearest-neighbour order from ``here`` (straight lines between tour ends, a k-d
    tree), each as (room, walked backwards): the direction whose entry is nearer."""
    if len(rooms) == 0:
        return []
    from scipy.spatial import cKDTree  # only large buildings sweep: scipy.spatial takes a second to import

    entries = np.array([survey.tours[j][[0, -1]] for j in rooms.tolist()]).reshape(-1, 3)  # [2m, 3]
    left = np.ones(len(rooms), bool)
    out: list[tuple[int, bool]] = []
    tree, alive = cKDTree(entries), np.arange(len(entries))
    while left.any():
        k = 2
        while True:
            _dist, found = tree.query(here, k=min(k, len(alive)))
            found = np.atleast_1d(found)
            open_ = [int(alive[f]) for f in found if left[alive[f] // 2]]
            if open_ or k >= len(alive):
                break
            k *= 4
        pick = open_[0]
        room, backward = divmod(pick, 2)
        left[room] = False
        out.append((int(rooms[room]), bool(backward)))
        here = survey.tours[int(rooms[room])][0 if backward else -1]
        if 4 * left.sum() < len(alive) and left.any():  # rebuild the tree on the rooms left
            alive = np.flatnonzero(np.repeat(left, 2))
            tree = cKDTree(entries[alive])
    return out


def _end(survey: _Survey, room: int, backward: bool, entry: bool) -> tuple[Vec3, str]:
    """The entry (or exit) spot of room ``room``'s tour walked as given, as a travel query."""
    x, y, z = survey.tours[room][-1 if backward == entry else 0].tolist()
    return (x, y, z), survey.rooms[room]


def _walk(survey: _Survey, states: IndexArray) -> tuple[list[tuple[int, bool]], list[float]]:
    """The rooms (index, walked backwards) of the core's room states, with the core rooms they miss appended
    nearest first (those of positive mass before the others), then the rooms outside the core swept nearest
    first (likewise); and the metres into each core room's first spot."""
    seq, n = survey.seq, len(survey.core)
    missing = np.setdiff1d(np.arange(n), items_of(states, 2))
    for rest in (missing[seq.mass[0, missing] > 0], missing[seq.mass[0, missing] <= 0]):
        if len(rest):
            allowed = np.isin(np.arange(n), rest)[None]
            after = states[-1:] if len(states) else None
            states = np.concatenate([states, grow(seq, nearest_rule, allowed, after, len(rest))[0]])
    walk = [(int(survey.core[s // 2]), bool(s % 2)) for s in states.tolist()]
    previous = [seq.states, *states[:-1].tolist()][: len(states)]
    legs = [float(seq.travel[0, a, b]) for a, b in zip(previous, states.tolist(), strict=True)]
    outside = np.setdiff1d(np.arange(len(survey.rooms)), survey.core)
    if len(outside) and walk:
        mass = np.array([survey.masses[j].sum() for j in outside.tolist()])
        for rest in (outside[mass > 0], outside[mass <= 0]):
            walk.extend(_sweep(survey, rest, np.asarray(_end(survey, *walk[-1], entry=False)[0])))
    return walk, legs


def _finish(survey: _Survey, travel: Travel, states: IndexArray, method: str, budget_ms: float, began: float) -> Plan:
    """The plan of the core's room states (``_walk``), the legs between the swept rooms from ``travel``."""
    walk, legs = _walk(survey, states)
    if len(legs) < len(walk):
        sources = [_end(survey, *walk[k - 1], entry=False) for k in range(len(legs), len(walk))]
        targets = [_end(survey, *walk[k], entry=True) for k in range(len(legs), len(walk))]
        found = np.asarray(travel.legs(sources, targets), np.float64).reshape(-1)
        if not np.all(np.isfinite(found)):
            raise ValueError("travel: the rooms reachable from the start must be reachable from one another")
        legs.extend(found.tolist())
    return _assemble(survey, walk, legs, method, budget_ms, began)


def _assemble(
    survey: _Survey, walk: list[tuple[int, bool]], legs: list[float], method: str, budget_ms: float, began: float
) -> Plan:
    """The plan walking ``walk`` (room, backwards) with ``legs`` metres into each room's first spot."""
    rooms, points, distances, masses = [], [], [], []
    for (room, backward), leg in zip(walk, legs, strict=True):
        order = np.arange(len(survey.tours[room]))[:: -1 if backward else 1]
        rooms.extend([survey.rooms[room]] * len(order))
        points.append(survey.tours[room][order])
        distances.extend([leg, *survey.steps[room][order[:-1], order[1:]]])
        masses.append(survey.masses[room][order])
    distance = np.cumsum(distances).tolist()
    found = np.minimum(np.cumsum(np.concatenate([np.zeros(0), *masses])), 1.0).tolist()
    where = np.concatenate([np.zeros((0, 3)), *points]).tolist()
    waypoints = [Waypoint(r, (x, y, z), d, f) for r, (x, y, z), d, f in zip(rooms, where, distance, found, strict=True)]
    return Plan(
        waypoints=tuple(waypoints),
        expected_distance=expected_distance(waypoints),
        room_order=tuple(survey.rooms[room] for room, _ in walk),
        exact=method == "exact",
        unreachable=survey.unreachable,
        reachable_probability=survey.reachable_probability,
        method=method,
        time_budget_ms=budget_ms,
        planning_ms=(time.perf_counter() - began) * 1e3,
    )


def _vec3(point: ArrayLike) -> Vec3:
    """A point as three floats."""
    x, y, z = (float(v) for v in np.asarray(point, np.float64).reshape(3))
    return (x, y, z)


def _check_budget(time_budget_ms: float) -> None:
    if not time_budget_ms >= 0:
        raise ValueError(
            f"time_budget_ms must be >= 0 (math.inf: exact up to {EXACT_ROOMS_MAX} rooms), not {time_budget_ms}"
        )


def _room_order(
    seq: Sequencing, order: str, budget_ms: float, runs: int, seed: int, warm: IndexArray | None = None
) -> tuple[IndexArray, str]:
    """Room states of a single problem by the method ``order`` (see ``ORDERS``) and the method used: for
    "optimal", "exact" where ``runs`` programmes fit ``budget_ms``, else "local" (``warm``: its start)."""
    if order == "optimal":
        if exact_fits(seq.mass.shape[1], budget_ms, runs):
            return held_karp(seq), "exact"
        return heuristic(seq, warm), "local"
    if order == "probability":
        items = np.argsort(-seq.mass[0], kind="stable")
    elif order in ("nearest", "greedy"):
        items = items_of(grow(seq, nearest_rule if order == "nearest" else greedy_rule)[0], 2)
    else:
        items = np.random.default_rng(seed).permutation(seq.mass.shape[1])
    return orient(seq, items), order


def _ordered(
    survey: _Survey, order: str, budget_ms: float, runs: int, seed: int, warm: IndexArray | None = None
) -> tuple[IndexArray, str]:
    """The core states by ``order`` ``[core rooms of positive mass]`` and the method used (``warm``: the states
    of an earlier plan of the same survey, the local search's start where it covers every room of positive
    mass)."""
    positive = np.flatnonzero(survey.seq.mass[0] > 0)
    if len(positive) == 0:
        return np.zeros(0, np.intp), "exact"
    sub, states = subset(survey.seq, positive)
    position = {int(state): i for i, state in enumerate(states)}
    kept = [] if warm is None else [position[int(s)] for s in warm if int(s) in position]
    start = np.array(kept, np.intp) if len(kept) == len(positive) else None
    picked, method = _room_order(sub, order, budget_ms, runs, seed, start)
    return states[picked], method


def plan_orders(
    start: ArrayLike,
    start_room: str,
    beliefs: Sequence[RoomBelief],
    travel: Travel,
    orders: Sequence[str] = ORDERS,
    time_budget_ms: float = TIME_BUDGET_MS,
    seed: int = 0,
) -> dict[str, Plan]:
    """``plan_rooms`` for each of ``orders``, sharing the tours and travel queries."""
    if unknown := [o for o in orders if o not in ORDERS]:
        raise ValueError(f"orders must be among {ORDERS}, not {unknown}")
    _check_budget(time_budget_ms)
    began = time.perf_counter()
    survey = _survey(_vec3(start), start_room, beliefs, travel)
    return {
        order: _finish(survey, travel, *_ordered(survey, order, time_budget_ms, 1, seed), time_budget_ms, began)
        for order in orders
    }


def _rescaled(survey: _Survey, room_mass: FloatArray) -> _Survey:
    """The survey with room j's found mass set to ``room_mass[j]`` (normalised), the tours unchanged: the
    bonus is linear in a room's mass, and the in-room orders do not depend on its scale."""
    old = np.array([m.sum() for m in survey.masses], np.float64)
    total = float(room_mass.sum())
    new = room_mass / total if total > 0 else old
    factor = np.divide(new, old, out=np.zeros_like(old), where=old > 0)
    core = factor[survey.core]
    seq = replace(survey.seq, mass=survey.seq.mass * core[None], bonus=survey.seq.bonus * np.repeat(core, 2)[None])
    return replace(survey, masses=tuple(m * f for m, f in zip(survey.masses, factor, strict=True)), seq=seq)


def plan_independent(
    start: ArrayLike,
    start_room: str,
    beliefs: Sequence[RoomBelief],
    travel: Travel,
    order: str = "optimal",
    time_budget_ms: float = TIME_BUDGET_MS,
    seed: int = 0,
    rounds: int = 2,
) -> Plan:
    """``plan_rooms`` for rooms that hold the target independently, each with ``probability`` q_r (several
    rooms may hold one: chairs, plants, sinks). The masses the planner sums are those of "found first here"
    along the previous round's order, ``q_r * prod(1 - q_j)`` over the rooms j before r; round 1 takes q
    (a single object). Tours and travel are computed once; each round re-plans on the rescaled masses (by
    local search, it starts from the previous round's order: on Benevolence, fresh seeds as well changed no
    distance). The exact programme runs where ``rounds`` of it fit ``time_budget_ms``.
    Two rounds by default: on the 50-room benchmark the second cuts E[D] from 254 to 174 m, a third
    changes nothing."""
    if order not in ORDERS or rounds < 1:
        raise ValueError(f"order must be in {ORDERS}, rounds >= 1")
    _check_budget(time_budget_ms)
    began = time.perf_counter()
    survey = _survey(_vec3(start), start_room, beliefs, travel)
    presence = {b.room: min(max(float(b.probability), 0.0), 1.0) for b in beliefs}
    q = np.array([presence[room] for room in survey.rooms], np.float64)
    states, method = _ordered(survey, order, time_budget_ms, rounds, seed)
    planned = survey
    for _round in range(rounds - 1):
        weights, survival = np.zeros(len(q)), 1.0
        for room, _backward in _walk(planned, states)[0]:
            weights[room] = survival * q[room]
            survival *= 1.0 - q[room]
        planned = _rescaled(survey, weights)
        states, method = _ordered(planned, order, time_budget_ms, rounds, seed, warm=states)
    return _finish(planned, travel, states, method, time_budget_ms, began)


def plan_rooms(
    start: ArrayLike,
    start_room: str,
    beliefs: Sequence[RoomBelief],
    travel: Travel,
    time_budget_ms: float = TIME_BUDGET_MS,
    order: str = "optimal",
    seed: int = 0,
) -> Plan:
    """The order of rooms and spots from ``start`` (metres, in ``start_room``) over every reachable room of
    ``beliefs`` (one target: the room probabilities sum to at most 1).

    ``order``: "optimal" (exact where the programme's predicted time fits ``time_budget_ms``, at most
    ``exact.EXACT_ROOMS_MAX`` rooms of positive mass; local search otherwise), or a baseline room order:
    "probability" (decreasing), "nearest" (nearest unvisited next), "greedy" (most probability per metre
    next) or "random" (seeded by ``seed``). See the module docstring for the model.
    """
    return plan_orders(start, start_room, beliefs, travel, (order,), time_budget_ms, seed)[order]


def plan_order(
    start: ArrayLike, start_room: str, beliefs: Sequence[RoomBelief], travel: Travel, rooms: Sequence[str]
) -> Plan:
    """The plan visiting ``rooms`` in the given order (unreachable ones skipped, unlisted ones appended nearest
    first, those of positive mass before the others), with the same tours and the best directions: scores any
    room order, e.g. a language model's."""
    unknown = set(rooms) - {b.room for b in beliefs}
    if unknown or len(set(rooms)) != len(rooms):
        raise ValueError(f"rooms must be distinct rooms of the beliefs; unknown: {sorted(unknown)}")
    began = time.perf_counter()
    survey = _survey(_vec3(start), start_room, beliefs, travel, first=rooms)
    position = {int(room): i for i, room in enumerate(survey.core)}
    index = {room: position[i] for i, room in enumerate(survey.rooms) if i in position}
    items = np.array([index[r] for r in rooms if r in index], np.intp)
    return _finish(survey, travel, orient(survey.seq, items), "given", math.inf, began)
