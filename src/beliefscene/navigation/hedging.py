"""Hedged room beliefs for the building search: calibrated P(target in room) and the beliefs the planner plans on.

Applied where room beliefs are fed to the planner (``search.plan_search``, ``evaluation.evaluate_building``),
after ``beliefs.presence_probabilities`` and ``beliefs.search_maps``:

1. **Calibration.** The evidence q_r (rooms independent) is conditioned on the target being in the building,
   ``conditioned``: ``q_r / (1 - prod_j (1 - q_j))``, P(room r holds one | one is somewhere). That goes
   through a logistic map of its logit, one per ``MAPS``: ``known`` rooms (a type of the ontology's),
   ``untyped`` ones (no type, or one the ontology does not know) and ``weak`` ones: rooms of a type the
   ontology and the training world know little of (``WEAK_TYPES``), judged as untyped rooms are
   (``trusted_types``: their type is withheld, so their presence comes from what they show and their box),
   with a map of their own (fitted on the generator's gyms, spas, bars, offices, classrooms ...).
   The maps are fitted on procedural buildings (``scripts/room_calibration.py``; measured on the given real
   buildings, and against leave-one-building-out fits, in ``docs/search.md``) and shipped in
   ``resources/room_calibration.json``.
2. **The plan's beliefs.** The planner gets the calibrated claims or (``calibrated`` false) the evidence,
   raised to the power ``temper``, mixed with their mean (an uninformed distribution over rooms) by
   ``room_mix``, and in-room maps ``(1 - spot_mix) * model + spot_mix * even``. The settings are chosen by
   leave-one-building-out on the given buildings (``scripts/hedge_planner.py``); none beat the evidence
   as it is, so the shipped table plans on it unchanged.
3. **The order check** (``check_orders``). Three candidate plans: the planner's (the evidence, the model's
   in-room maps), the same with even in-room spots, and the latency-ontology order (Omega, even spots). Each
   is scored by ``expected_walk`` under beliefs that trust neither the model's in-room maps nor its room
   probabilities alone: the evidence's room shares mixed with Omega's by ``check_omega_weight``, even spots;
   the lowest wins. The weight is chosen on procedural buildings and by leave-one-building-out on the given
   ones (``scripts/hedge_planner.py --grid check``). A fourth candidate, where the table names a
   ``check_split_share``: the planner on rooms split into their likely spots and the rest (``split_rooms``),
   two stops the sequencer may order apart (``SPLIT_CHECKED``; measured with ``--split``; off in the shipped
   table, see ``docs/search.md``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.compose import inside_mask
from beliefscene.composition.presence import OntologyLike, known_type
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.navigation.beliefs import shares, with_presence, with_shares
from beliefscene.navigation.planner import TIME_BUDGET_MS, Plan, RoomBelief, Travel, plan_independent, plan_rooms

GROUPS = ("known", "weak", "untyped")
"""Room groups, measured apart (``room_calibration``)."""

MAPS = ("known", "weak", "untyped")
"""The calibration maps, one per group (``weak`` rooms are judged as untyped ones, ``trusted_types``, and are
calibrated apart: the procedural world's weak rooms are under-confident where the untyped ones are not)."""

WEAK_TYPES = frozenset(
    {"spa", "sauna", "gym", "lobby", "bar", "classroom", "meeting room", "meeting_room", "office", "garage",
     "porch", "outdoor"}
)  # fmt: skip
"""Room types (as given, lower case, or as the ontology names them) that the ontology and the training world
know little of (issue 31's list): their type is withheld (``trusted_types``) and the ``weak`` map calibrates
them; they are measured as a group of their own."""

TABLE = "resources/room_calibration.json"
FORMAT = "beliefscene.room_calibration/1"
EPS = 1e-6


def _name(raw: str | None) -> str:
    return " ".join((raw or "").strip().lower().replace("_", " ").split())


def room_group(raw_type: str | None, ontology: OntologyLike) -> int:
    """The index in ``GROUPS`` of a room of type ``raw_type`` (as the scene gives it)."""
    mapped = known_type(raw_type, ontology)
    if _name(raw_type) in WEAK_TYPES or (mapped is not None and mapped in WEAK_TYPES):
        return GROUPS.index("weak")
    return GROUPS.index("untyped" if mapped is None else "known")


def map_index(group: int) -> int:
    """The index in ``MAPS`` of the map that calibrates a room of group ``group`` (index in ``GROUPS``)."""
    return MAPS.index(GROUPS[group])


def trusted_types(scene: SceneGraph, ontology: OntologyLike) -> SceneGraph:
    """The scene with the type of every ``weak`` room withheld: its presence is inferred from what it shows
    and its box (the untyped rooms' way), whose calibration was measured, not from an Omega row that no
    training building checked."""
    weak = GROUPS.index("weak")
    rooms = tuple(replace(r, type=None) if room_group(r.type, ontology) == weak else r for r in scene.rooms)
    return replace(scene, rooms=rooms)


def room_groups(scene: SceneGraph, ontology: OntologyLike) -> NDArray[np.int64]:
    """``room_group`` of every room ``[rooms]``."""
    return np.array([room_group(room.type, ontology) for room in scene.rooms], np.int64)


def type_name(raw_type: str | None, ontology: OntologyLike) -> str:
    """A room type's name for reports: as given (lower case), ``untyped`` when none is given."""
    return _name(raw_type) or "untyped"


def conditioned(presence: NDArray[np.floating]) -> NDArray[np.float64]:
    """P(room r holds one | the building holds one) ``[rooms]`` of independent presences q ``[rooms]``:
    ``q_r / (1 - prod (1 - q_j))`` (all 0: 0)."""
    q = np.clip(np.asarray(presence, np.float64), 0.0, 1.0)
    some = 1.0 - np.prod(1.0 - q)
    return q / some if some > 0 else np.zeros_like(q)


def _logit(p: NDArray[np.float64]) -> NDArray[np.float64]:
    p = np.clip(p, EPS, 1.0 - EPS)
    return np.log(p / (1.0 - p))


def fit_group(raw: NDArray[np.float64], outcome: NDArray[np.bool_], ridge: float = 1e-3) -> list[float]:
    """``[slope, intercept]`` of the logistic map ``sigmoid(slope * logit(raw) + intercept)`` that maximises
    the likelihood of ``outcome`` (Newton's method, a tiny ridge for separable claims)."""
    x = np.column_stack([_logit(np.asarray(raw, np.float64)), np.ones(len(raw))])
    y = np.asarray(outcome, np.float64)
    w = np.array([1.0, 0.0])
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-(x @ w)))
        grad = x.T @ (p - y) + ridge * w
        hess = (x * (p * (1 - p))[:, None]).T @ x + ridge * np.eye(2)
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-9:
            break
    return [round(float(w[0]), 6), round(float(w[1]), 6)]


@lru_cache(maxsize=1)
def shipped_table() -> dict[str, Any]:
    """The shipped table (``TABLE``): ``groups`` {map: [slope, intercept]} (``MAPS``), ``room_mix``, ``spot_mix``."""
    data = json.loads(resources.files("beliefscene").joinpath(TABLE).read_text("utf-8"))
    if not isinstance(data, dict) or data.get("format") != FORMAT or set(data.get("groups", {})) != set(MAPS):
        raise BeliefSceneError(f"{TABLE}: not a {FORMAT} table with the maps {', '.join(MAPS)}")
    return data


def calibrate_conditioned(
    cond: NDArray[np.floating], groups: NDArray[np.int64], table: dict[str, Any] | None = None
) -> NDArray[np.float64]:
    """Calibrated P(room holds one | one in the building) ``[rooms]`` from ``conditioned`` claims ``[rooms]``
    and each room's group ``[rooms]``, by the table's per-group logistic maps (None: the shipped table)."""
    maps = (shipped_table() if table is None else table)["groups"]
    coef = np.array([maps[MAPS[map_index(g)]] for g in np.asarray(groups, np.int64)], np.float64).reshape(-1, 2)
    z = coef[:, 0] * _logit(np.asarray(cond, np.float64)) + coef[:, 1]
    return np.asarray(1.0 / (1.0 + np.exp(-z)), np.float64)


def calibrated_presence(
    presence: NDArray[np.floating], groups: NDArray[np.int64], table: dict[str, Any] | None = None
) -> NDArray[np.float64]:
    """``calibrate_conditioned`` of the ``conditioned`` evidence ``[rooms]``."""
    return calibrate_conditioned(conditioned(presence), groups, table)


@dataclass(frozen=True)
class Hedged:
    """What the planner gets, each ``[rooms]``: ``evidence`` the presence q_r as asked (rooms independent),
    ``calibrated`` the calibrated P(room holds one | one is in the building), ``planning`` the room
    probabilities it plans on; ``maps`` its in-room maps ``[rooms, S, S]``."""

    evidence: NDArray[np.float64]
    calibrated: NDArray[np.float64]
    planning: NDArray[np.float64]
    maps: NDArray[np.float64] | None


def mixed_maps(scene: SceneGraph, maps: NDArray[np.floating], spot_mix: float) -> NDArray[np.float64]:
    """``(1 - spot_mix) * maps + spot_mix * even`` ``[rooms, S, S]``, even: uniform over each room's inside cells."""
    maps = np.asarray(maps, np.float64)
    if spot_mix <= 0:
        return maps
    even = np.stack([inside_mask(room, maps.shape[-1]).astype(np.float64) for room in scene.rooms])
    even /= np.maximum(even.sum(axis=(1, 2), keepdims=True), 1.0)
    return (1.0 - spot_mix) * maps + spot_mix * even


def hedge(
    scene: SceneGraph,
    presence_of: Callable[[SceneGraph], NDArray[np.floating]],
    maps: NDArray[np.floating] | None,
    ontology: OntologyLike,
    table: dict[str, Any] | None = None,
) -> Hedged:
    """The hedged beliefs of a building search from the evidence ``presence_of(graph)`` ``[rooms]`` (the
    target's ``beliefs.presence_probabilities``; asked again with ``trusted_types`` when a room is weak) and
    the model's in-room ``maps`` ``[rooms, S, S]`` (None: even spots), by ``table`` (None: the shipped one).
    The planner plans on the calibrated claims or (``calibrated`` false) on the evidence, tempered by the power
    ``temper`` and mixed with their mean by ``room_mix``."""
    table = shipped_table() if table is None else table
    groups = room_groups(scene, ontology)
    given = np.asarray(presence_of(scene), np.float64)
    weak = groups == GROUPS.index("weak")
    trusted = np.asarray(presence_of(trusted_types(scene, ontology)), np.float64) if weak.any() else given
    c = calibrated_presence(trusted, groups, table)
    base = (c if table.get("calibrated", True) else np.clip(given, 0.0, 1.0)) ** float(table.get("temper", 1.0))
    mix = float(table.get("room_mix", 0.0))
    planning = (1.0 - mix) * base + mix * (base.mean() if len(base) else 0.0)
    spots = None if maps is None else mixed_maps(scene, maps, float(table.get("spot_mix", 0.0)))
    return Hedged(given, c, planning, spots)


CHECKED = ("planner", "planner-even", "latency-ontology")
"""The candidate orders of ``check_orders``, as ``evaluate-search`` names the methods that plan them."""

SPLIT_CHECKED = "planner-split"
"""The name of the fourth candidate (``split_rooms``), checked only where a split share is given."""

PART = "\x1frest"
"""Suffix of the room id of a room's second part (``split_rooms``); ``merged`` drops it."""


SPLIT_MODES = ("model", "even", "unlikely")
"""How ``split_rooms`` splits: ``model`` every room, the parts' masses the model's; ``even`` every room, the
parts as the model ranks its spots, the masses even over the room's spots; ``unlikely`` only the rooms of
probability below the mean (the likely rooms stay whole), the model's masses."""


def split_rooms(model: Sequence[RoomBelief], share: float, mode: str = "model") -> list[RoomBelief]:
    """Each room of ``model`` as two stops the planner may order apart: its likely part, the fewest spots that
    hold ``share`` of the model's in-room mass, and the rest (room id + ``PART``), each with its part of the
    room's probability and its spots' masses renormalised (``mode``: one of ``SPLIT_MODES``). Rooms of fewer
    than 3 spots, or whose likely part would hold all but one spot, stay whole."""
    if mode not in SPLIT_MODES:
        raise ValueError(f"mode must be one of {SPLIT_MODES}, not {mode!r}")
    mean = float(np.mean([b.probability for b in model])) if model else 0.0
    out: list[RoomBelief] = []
    for belief in model:
        mass = np.asarray(belief.spot_probability, np.float64)
        mass = mass / mass.sum() if mass.sum() > 0 else np.full(len(mass), 1.0 / len(mass))
        ranked = np.argsort(-mass, kind="stable")
        k = int(np.searchsorted(np.cumsum(mass[ranked]), share - EPS)) + 1
        if mode == "even":
            mass = np.full(len(mass), 1.0 / len(mass))
        if len(mass) < 3 or k >= len(mass) - 1 or (mode == "unlikely" and belief.probability >= mean):
            out.append(replace(belief, spot_probability=mass))
            continue
        for part, room in ((ranked[:k], belief.room), (ranked[k:], belief.room + PART)):
            inside = float(mass[part].sum())
            out.append(RoomBelief(room, belief.probability * inside, np.asarray(belief.spots)[part],
                                  mass[part] / max(inside, EPS)))  # fmt: skip
    return out


def _room(room: str) -> str:
    return room.removesuffix(PART)


@dataclass(frozen=True)
class _Parts:
    """A ``Travel`` over ``split_rooms``' parts: each part travels as its room."""

    travel: Travel

    def distances(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> NDArray:
        return self.travel.distances([(p, _room(r)) for p, r in sources], [(p, _room(r)) for p, r in targets])

    def legs(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> NDArray:
        return self.travel.legs([(p, _room(r)) for p, r in sources], [(p, _room(r)) for p, r in targets])


def merged(plan: Plan) -> Plan:
    """A plan over ``split_rooms``' parts with each waypoint in its room; ``room_order`` each room once, in the
    order its first part is entered."""
    waypoints = tuple(replace(w, room=_room(w.room)) for w in plan.waypoints)
    order = tuple(dict.fromkeys(_room(r) for r in plan.room_order))
    unreachable = tuple(dict.fromkeys(_room(r) for r in plan.unreachable))
    return replace(plan, waypoints=waypoints, room_order=order, unreachable=unreachable)


@dataclass(frozen=True)
class OrderCheck:
    """The plan ``check_orders`` chose: ``chosen`` (one of ``CHECKED``), ``expected_m`` {candidate: metres
    expected under the judging beliefs}, ``omega_weight`` the share of Omega in them (None: no check ran)."""

    plan: Plan
    chosen: str
    expected_m: dict[str, float]
    omega_weight: float | None


def expected_walk(plan: Plan, beliefs: Sequence[RoomBelief]) -> float:
    """Expected metres until found along ``plan`` for one target spread by ``beliefs`` (room probability x
    spot mass; renormalised over the rooms the plan visits): each spot's mass is charged at the distance of
    the plan's waypoint of its room nearest to it (XY)."""
    by_room: dict[str, list[tuple[float, float, float]]] = {}
    for w in plan.waypoints:
        by_room.setdefault(w.room, []).append((w.position[0], w.position[1], w.distance))
    total = mass = 0.0
    for belief in beliefs:
        points = by_room.get(belief.room)
        if belief.probability <= 0 or not points:
            continue
        walk = np.array(points, np.float64)  # [waypoints, 3]: x, y, metres
        spots = np.asarray(belief.spots, np.float64)[:, :2]
        nearest = np.argmin(((spots[:, None, :] - walk[None, :, :2]) ** 2).sum(axis=2), axis=1)
        weights = np.asarray(belief.spot_probability, np.float64)
        weights = belief.probability * weights / max(float(weights.sum()), EPS)
        total += float(np.sum(weights * walk[nearest, 2]))
        mass += float(weights.sum())
    return total / mass if mass > 0 else 0.0


def candidate_plans(
    start: Vec3,
    start_room: str,
    presence: NDArray[np.floating],
    model: Sequence[RoomBelief],
    even: Sequence[RoomBelief],
    prior: Sequence[RoomBelief],
    travel: Travel,
    time_budget_ms: float = TIME_BUDGET_MS,
    seed: int = 0,
    split: float | None = None,
    split_mode: str = "model",
) -> dict[str, Plan]:
    """The plans of ``CHECKED`` from ``start`` in ``start_room``: the planner's on ``presence`` q_r ``[rooms]``
    with the ``model`` beliefs (the model's in-room spots), the same with the ``even`` ones, the
    latency-ontology order on ``prior`` (Omega's room shares, the spots of ``even``) and, where ``split`` is
    given, ``SPLIT_CHECKED``: the planner's on the ``model`` beliefs split (``split_rooms``, that share,
    ``split_mode``) into likely parts and the rest (each part's presence its share of q_r)."""
    plans = {
        CHECKED[0]: _planner(start, start_room, model, presence, travel, time_budget_ms, seed),
        CHECKED[1]: _planner(start, start_room, even, presence, travel, time_budget_ms, seed),
        CHECKED[2]: plan_rooms(start, start_room, prior, travel, time_budget_ms),
    }
    if split is not None:
        parts = split_rooms(with_presence(model, presence), split, split_mode)
        plan = plan_independent(start, start_room, parts, _Parts(travel), "optimal", time_budget_ms, seed)
        plans[SPLIT_CHECKED] = merged(plan)
    return plans


def _planner(
    start: Vec3,
    start_room: str,
    beliefs: Sequence[RoomBelief],
    presence: NDArray[np.floating],
    travel: Travel,
    time_budget_ms: float,
    seed: int,
) -> Plan:
    """The planner's plan on ``beliefs`` with room presences ``presence`` q_r ``[rooms]``."""
    return plan_independent(
        start, start_room, with_presence(beliefs, presence), travel, "optimal", time_budget_ms, seed
    )


def choose_plan(
    plans: dict[str, Plan],
    presence: NDArray[np.floating],
    even: Sequence[RoomBelief],
    prior: Sequence[RoomBelief],
    omega_weight: float,
) -> OrderCheck:
    """The plan of ``plans`` (``candidate_plans``) of least ``expected_walk`` under ``even`` with room shares
    ``(1 - w) shares(q) + w Omega`` (``w = omega_weight``, q = ``presence`` ``[rooms]``, Omega the shares of
    ``prior``); ties go to the first of ``CHECKED``."""
    omega = np.array([b.probability for b in prior], np.float64)
    w = float(omega_weight)
    judge = with_shares(even, (1.0 - w) * shares(presence) + w * shares(omega))
    expected = {name: expected_walk(plan, judge) for name, plan in plans.items()}
    chosen = min((name for name in (*CHECKED, SPLIT_CHECKED) if name in plans), key=lambda name: expected[name])
    return OrderCheck(plans[chosen], chosen, expected, w)


def check_orders(
    start: Vec3,
    start_room: str,
    presence: NDArray[np.floating],
    model: Sequence[RoomBelief],
    even: Sequence[RoomBelief],
    prior: Sequence[RoomBelief],
    travel: Travel,
    omega_weight: float | None = None,
    time_budget_ms: float = TIME_BUDGET_MS,
    seed: int = 0,
) -> OrderCheck:
    """The planner's plan checked against the others of ``CHECKED`` (``candidate_plans``, ``choose_plan``;
    arguments as there; and ``SPLIT_CHECKED`` where the shipped table has a ``check_split_share``, with
    ``check_split_mode``). ``omega_weight`` None: the shipped table's ``check_omega_weight``; where it has none
    (null), the planner's plan, unchecked."""
    table = shipped_table()
    weight = table.get("check_omega_weight") if omega_weight is None else omega_weight
    if weight is None:
        plan = _planner(start, start_room, model, presence, travel, time_budget_ms, seed)
        return OrderCheck(plan, CHECKED[0], {}, None)
    split, mode = table.get("check_split_share"), str(table.get("check_split_mode", "model"))
    plans = candidate_plans(start, start_room, presence, model, even, prior, travel, time_budget_ms, seed,
                            None if split is None else float(split), mode)  # fmt: skip
    return choose_plan(plans, presence, even, prior, float(weight))
