"""Find an object anywhere in a building: the plan (rooms, spots, metres) that minimises the expected distance.

``plan_search(scene, target, start)`` maps the target label as every other label is mapped (synonym
table, then the open vocabulary), reads the building's connectivity, builds the room beliefs
(``navigation.beliefs``) and orders rooms and spots (``navigation.planner``), that order checked against two
others (``hedging.check_orders``; ``SearchPlan.check``, ``order_check`` in ``plan.json``). An observed instance of
the target ends the question: the plan is the walk to the nearest one. ``plan_to_dict`` is the
``beliefscene.plan/1`` file (``../shared/DESIGN.md`` section 9).
"""

from __future__ import annotations

import itertools
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, listed
from beliefscene.core.labels import OTHER
from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.navigation.beliefs import (
    OntologyLike,
    SearchMapPredictor,
    half_size,
    ontology_probabilities,
    presence_probabilities,
    room_beliefs,
    search_maps,
    with_presence,
    with_shares,
)
from beliefscene.navigation.connectivity import connectivity_for
from beliefscene.navigation.hedging import OrderCheck, check_orders, hedge
from beliefscene.navigation.joining import JOIN_RULES
from beliefscene.navigation.planner import (
    TIME_BUDGET_MS,
    Plan,
    RoomBelief,
    Waypoint,
    plan_rooms,
)
from beliefscene.navigation.portals import Connectivity
from beliefscene.navigation.targets import TargetReading, read_target, unread_reason
from beliefscene.navigation.travel import TravelModel
from beliefscene.ontology.presence import outside_presence

PLAN_FORMAT = "beliefscene.plan/1"
SENSING_RADIUS_M = 1.0
"""Default sensing radius: the robot sees an object when a waypoint is within this distance of its footprint."""


@dataclass(frozen=True)
class SearchPlan:
    """A building search: the target as asked and as mapped, the start, the plan and P(target in room).
    ``informed`` False: nothing reads the target (``unread_reason``), the plan is the nearest-room sweep and the
    room probabilities are even."""

    target: str
    target_class: str
    start: Vec3
    start_room: str
    sensing_radius: float
    plan: Plan
    room_probabilities: dict[str, float]
    connectivity: Connectivity
    observed: bool
    planning_ms: float
    informed: bool = True
    in_building: dict[str, float] = field(default_factory=dict)
    """Calibrated P(target in room | it is in the building) (``navigation.hedging``)."""
    reading: TargetReading | None = None
    """How the target label was read (``read_target``)."""
    room_types: dict[str, str | None] = field(default_factory=dict)
    """Room id -> its type (None where the scene gives none)."""
    legs: tuple[Leg, ...] = ()
    """The walks between rooms, in visiting order: the first ``LEGS_LISTED`` room changes."""
    searched: tuple[str, ...] = ()
    """Rooms given as searched without a detection (``coverage``)."""
    walked: int = 0
    """Positions of the walked path given (``coverage``)."""
    detection_probability: float = 1.0
    """P(the target is seen | it is within the sensing radius of the searched area)."""
    check: OrderCheck | None = None
    """Which candidate order the plan is (``hedging.check_orders``); None where none was checked (an observed
    target, an unread one)."""

    @property
    def reachable_probability(self) -> float:
        """P(a target is in a room the start reaches | one is in the building): ``reachable_probability``."""
        return reachable_probability(self.room_probabilities, self.plan.unreachable)


@dataclass(frozen=True)
class Crossing:
    """One portal on a walk: its ``kind`` (door, stairs, passage, ...), ``position`` (the middle of its two
    ends, metres), the rooms it leads from and to, and ``level_change`` (levels climbed; negative: down)."""

    kind: str
    position: Vec3
    from_room: str
    to_room: str
    level_change: int


@dataclass(frozen=True)
class Leg:
    """The walk from the last waypoint of ``from_room`` (or the start) to the first of ``to_room``:
    ``distance`` metres (along the travel model) and the portals it goes through, in order."""

    from_room: str
    to_room: str
    distance: float
    portals: tuple[Crossing, ...]


LEGS_LISTED = 200
"""``plan.json`` lists the portals of the first this many walks between rooms (one Dijkstra each)."""


def plan_legs(scene: SceneGraph, travel: TravelModel, start: Vec3, start_room: str, plan: Plan) -> tuple[Leg, ...]:
    """The walks between rooms of ``plan`` from ``start``: one ``Leg`` per change of room along its waypoints
    (the first ``LEGS_LISTED``), with the portals the travel model's shortest walk uses (a search bounded by
    the leg's length; an unreachable leg lists none)."""
    level = {room.id: room.level for room in scene.rooms}
    legs: list[Leg] = []
    here, room, walked = start, start_room, 0.0
    for waypoint in plan.waypoints:
        if waypoint.room != room and len(legs) < LEGS_LISTED:
            leg = waypoint.distance - walked
            bound = leg * (1.0 + 1e-6) + 1e-3  # the planner's leg is this walk's length: the search stops there
            steps = travel.crossings(here, room, waypoint.position, waypoint.room, bound)
            steps = travel.crossings(here, room, waypoint.position, waypoint.room) if steps is None else steps
            crossings = []
            for portal, backward in steps or ():
                a, b = portal.rooms[::-1] if backward else portal.rooms
                x, y, z = (float(v) for v in np.mean(np.array(portal.ends, np.float64), axis=0))
                crossings.append(Crossing(portal.kind, (x, y, z), a, b, level[b] - level[a]))
            legs.append(Leg(room, waypoint.room, leg, tuple(crossings)))
        here, room, walked = waypoint.position, waypoint.room, waypoint.distance
    return tuple(legs)


DETECTION_PROBABILITY = 0.9
"""P(the robot sees the target | it is within the sensing radius of where the robot looked): the default
of the search session's Bayes update of what was covered without a detection."""
WALK_STEP_M = 0.25
"""A walked path is sampled every this many metres to find the spots within the sensing radius of it."""


def missed(q: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """Bayes' rule for a miss: P(target in room | not seen) ``[rooms]`` from the prior ``q`` ``[rooms]`` and
    ``seen`` ``[rooms]`` = P(seen | in room) = detection x the room's covered spot mass:
    ``q' = q (1 - seen) / (1 - q seen)``."""
    q = np.clip(np.asarray(q, np.float64), 0.0, 1.0)
    seen = np.clip(np.asarray(seen, np.float64), 0.0, 1.0)
    below = 1.0 - q * seen
    return np.divide(q * (1.0 - seen), below, out=np.zeros_like(q), where=below > 0)


MAX_WALK_SAMPLES = 100_000
"""A walked path is sampled at most this many times (a longer path is sampled more coarsely)."""


def _walk_samples(walked: Sequence[Vec3]) -> np.ndarray:
    """``[n, 3]`` points every ``WALK_STEP_M`` (coarser beyond ``MAX_WALK_SAMPLES`` points) along the polyline
    ``walked`` (its corners included)."""
    points = np.asarray(walked, np.float64).reshape(-1, 3)
    if len(points) < 2:
        return points
    lengths = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1)
    step = max(WALK_STEP_M, float(lengths.sum()) / MAX_WALK_SAMPLES)
    parts = [points[:1]]
    for (a, b), length in zip(itertools.pairwise(points), lengths, strict=True):
        steps = max(1, min(MAX_WALK_SAMPLES, int(np.ceil(length / step))))
        parts.append(a + (b - a) * (np.arange(1, steps + 1)[:, None] / steps))
    return np.concatenate(parts)


def covered(
    beliefs: Sequence[RoomBelief],
    travel: TravelModel,
    searched: Sequence[str],
    walked: Sequence[Vec3],
    sensing_radius: float,
    detection: float,
) -> tuple[list[RoomBelief], np.ndarray]:
    """What was covered without a detection: a room of ``searched`` wholly, else each spot within
    ``sensing_radius`` (XY) of a point of the ``walked`` path in the same room (walls block the view). Returns
    the beliefs with each room's spot masses updated by Bayes' rule (a covered spot's mass times
    ``1 - detection``, renormalised) and ``[rooms]`` P(seen | in room): ``detection`` x the covered mass."""
    samples = _walk_samples(walked)
    rooms = np.array([travel.room_at((float(x), float(y), float(z))) for x, y, z in samples.tolist()], dtype=object)
    done = set(searched)
    out, seen = [], np.zeros(len(beliefs))
    for i, belief in enumerate(beliefs):
        spots = np.asarray(belief.spots, np.float64)
        mask = np.ones(len(spots), bool) if belief.room in done else np.zeros(len(spots), bool)
        near = samples[rooms == belief.room] if len(samples) else samples
        if not mask.all() and len(near):
            from scipy.spatial import cKDTree  # only walked paths need it: slow to import

            gap, _ = cKDTree(near[:, :2]).query(spots[:, :2], distance_upper_bound=sensing_radius * (1 + 1e-9))
            mask |= np.isfinite(gap)
        mass = np.asarray(belief.spot_probability, np.float64)
        mass = mass / mass.sum() if mass.sum() > 0 else np.full(len(mass), 1.0 / len(mass))
        seen[i] = detection * float(mass[mask].sum())
        after = mass * np.where(mask, 1.0 - detection, 1.0)
        if mask.any() and after.sum() > 0:
            belief = replace(belief, spot_probability=after / after.sum())
        out.append(belief)
    return out, seen


def reachable_probability(probabilities: dict[str, float], unreachable: Sequence[str]) -> float:
    """P(at least one target lies in a reachable room | at least one lies in the building), rooms holding one
    independently with ``probabilities`` (room id -> q_r): ``(1 - prod_reachable (1 - q)) / (1 - prod_all
    (1 - q))``. (``Plan.reachable_probability`` of ``plan_independent`` sums the q_r: not a probability.)
    With no mass anywhere, the share of rooms reached."""
    left_out = set(unreachable)
    q = np.clip(np.array(list(probabilities.values()), np.float64), 0.0, 1.0)
    reached = np.array([room not in left_out for room in probabilities], bool)
    anywhere = 1.0 - float(np.prod(1.0 - q))
    if anywhere <= 0.0:
        return float(reached.mean()) if len(reached) else 1.0
    return min(max((1.0 - float(np.prod(1.0 - q[reached]))) / anywhere, 0.0), 1.0)


def resolve_start(scene: SceneGraph, travel: TravelModel, start: str | Vec3 | None) -> tuple[Vec3, str]:
    """The start point and its room: a room id (its box centre, on the floor), a point (in a room's box),
    or None (the first room)."""
    if not scene.rooms:
        raise BeliefSceneError(f"scene {scene.id}: the building has no rooms to search")
    if start is None or isinstance(start, str):
        room_id = scene.rooms[0].id if start is None else start
        try:
            room = scene.room(room_id)
        except KeyError:
            known = ", ".join(r.id for r in scene.rooms[:8])
            raise BeliefSceneError(f"start room {room_id!r} is not in the scene (rooms: {known}, ...)") from None
        low, high = room.bounds.min, room.bounds.max
        return ((low[0] + high[0]) / 2, (low[1] + high[1]) / 2, low[2]), room.id
    point = (float(start[0]), float(start[1]), float(start[2]))
    if not all(math.isfinite(v) for v in point):
        raise BeliefSceneError(f"start {list(point)} is not a finite point")
    inside = travel.room_at(point)
    if inside is None:
        raise BeliefSceneError(f"start {[round(v, 2) for v in point]} is outside every room of {scene.id}")
    return point, inside


def _observed_plan(scene: SceneGraph, target: str, start: Vec3, start_room: str, travel: TravelModel) -> Plan | None:
    """The walk to the nearest observed instance of ``target``, or None when none is observed."""
    seen = [(o.position, room.id) for room in scene.rooms for o in room.objects if o.class_name == target]
    if not seen or target == OTHER:
        return None
    distances = travel.distances([(start, start_room)], seen)[0]
    best = int(np.argmin(distances))
    if not np.isfinite(distances[best]):
        return None
    position, room_id = seen[best]
    waypoint = Waypoint(room_id, position, float(distances[best]), 1.0)
    return Plan((waypoint,), float(distances[best]), (room_id,), True, (), 1.0)


def plan_search(
    scene: SceneGraph,
    target: str,
    start: str | Vec3 | None = None,
    sensing_radius: float = SENSING_RADIUS_M,
    predictor: SearchMapPredictor | None = None,
    ontology: OntologyLike | None = None,
    connectivity: Connectivity | str | Path | None = None,
    scene_path: str | Path | None = None,
    time_budget_ms: float = TIME_BUDGET_MS,
    searched: Sequence[str] = (),
    walked: Sequence[Vec3] = (),
    detection: float = DETECTION_PROBABILITY,
    unobserved: Sequence[str] = (),
) -> SearchPlan:
    """Plan the search for ``target`` (any label) from ``start`` (a room id, a point in metres, or None:
    the first room). ``predictor`` None: the shipped model; ``ontology`` None: the shipped ontology;
    ``connectivity``: read already, a file (Gibson ``building.yaml`` or Matterport navigation graph), or
    None (found beside ``scene_path``, else what the scene carries, else touching boxes with a warning);
    ``time_budget_ms``: the order is exact where that fits, local search otherwise (``planner``).
    ``searched`` (room ids) and ``walked`` (``[n, 3]`` metres, a polyline) were covered without seeing the
    target: their rooms and spots are lowered by Bayes' rule with P(seen | covered) = ``detection``
    (``covered``, ``missed``). ``unobserved`` (room ids): rooms not looked into yet, whose objects the graph
    cannot show; their evidence is the prior of their type and box (``presence.room_presence``)."""
    if not math.isfinite(sensing_radius) or sensing_radius <= 0:
        raise BeliefSceneError(f"sensing radius must be a positive number of metres, not {sensing_radius}")
    if not 0.0 <= detection <= 1.0:
        raise BeliefSceneError(f"detection probability must be in [0, 1], not {detection}")
    known = {room.id for room in scene.rooms}
    if unknown := [r for r in searched if r not in known]:
        raise BeliefSceneError(f"searched room {unknown[0]!r} is not in the scene (rooms: {listed(sorted(known))})")
    reading = read_target(target)
    mapped = reading.target_class
    if not isinstance(connectivity, Connectivity):
        connectivity = connectivity_for(scene, connectivity, scene_path)
    travel = TravelModel(scene, connectivity)
    point, start_room = resolve_start(scene, travel, start)
    began = time.perf_counter()
    plan = _observed_plan(scene, mapped, point, start_room, travel)
    observed, informed = plan is not None, True
    check = None
    reason = unread_reason(target) if plan is None and mapped == OTHER else None
    if reason is not None:
        warnings.warn(f"target {target!r}: {reason}; no room is likelier than another, so the plan is the "
                      "uninformed nearest-room sweep", BeliefSceneWarning, stacklevel=2)  # fmt: skip
        began = time.perf_counter()
        even = np.full(len(scene.rooms), 1.0 / len(scene.rooms))
        beliefs = room_beliefs(scene, even, None, sensing_radius, object_half_size=half_size(OTHER))
        beliefs, seen = covered(beliefs, travel, searched, walked, sensing_radius, detection)
        even = missed(even, seen)
        plan = plan_rooms(point, start_room, with_presence(beliefs, even), travel, time_budget_ms, order="nearest")
        probabilities = {b.room: float(q) for b, q in zip(beliefs, even, strict=True)}
        in_building = probabilities
        informed = False
    elif plan is None:
        if ontology is None:
            from beliefscene.ontology import default_ontology

            ontology = default_ontology()
        if predictor is None:
            from beliefscene.learning.inference import load_run

            predictor = load_run(None)
        began = time.perf_counter()  # planning time: beliefs and order, not loading the model

        def evidence(graph: SceneGraph) -> np.ndarray:
            outside = outside_presence(graph, target, ontology) if mapped == OTHER else None
            return presence_probabilities(graph, mapped, ontology, unobserved) if outside is None else outside

        hedged = hedge(scene, evidence, search_maps(scene, mapped, predictor), ontology)  # navigation.hedging
        size = half_size(mapped)
        beliefs = room_beliefs(scene, hedged.planning, hedged.maps, sensing_radius, predictor.grid, size)
        beliefs, seen = covered(beliefs, travel, searched, walked, sensing_radius, detection)
        even_beliefs = room_beliefs(scene, hedged.planning, None, sensing_radius, predictor.grid, size)
        even_spots, _ = covered(even_beliefs, travel, searched, walked, sensing_radius, detection)
        prior = with_shares(even_spots, missed(ontology_probabilities(scene, mapped, ontology), seen))
        check = check_orders(point, start_room, missed(hedged.planning, seen), beliefs, even_spots, prior, travel,
                             time_budget_ms=time_budget_ms)  # fmt: skip
        plan = check.plan
        probabilities = {b.room: float(q) for b, q in zip(beliefs, missed(hedged.evidence, seen), strict=True)}
        in_building = {b.room: float(c) for b, c in zip(beliefs, missed(hedged.calibrated, seen), strict=True)}
    else:
        probabilities = {room.id: float(room.id == plan.room_order[0]) for room in scene.rooms}
        in_building = probabilities
    if plan.unreachable:
        held = reachable_probability(probabilities, plan.unreachable)
        warnings.warn(
            f"scene {scene.id}: no path from {start_room} reaches {len(plan.unreachable)} of {len(scene.rooms)} "
            f"rooms ({listed(plan.unreachable)}); the reachable part, which holds P = {held:.2f}, is planned",
            BeliefSceneWarning,
            stacklevel=2,
        )
    elapsed = (time.perf_counter() - began) * 1000.0
    types = {room.id: room.type for room in scene.rooms}
    legs = plan_legs(scene, travel, point, start_room, plan)
    return SearchPlan(target, mapped, point, start_room, sensing_radius, plan, probabilities, connectivity, observed,
                      elapsed, informed, in_building, reading, types, legs, tuple(searched), len(walked),
                      detection, check)  # fmt: skip


def _rounded(values: Any) -> list[float]:
    return [round(float(v), 4) for v in values]


def plan_to_dict(result: SearchPlan) -> dict[str, Any]:
    """The ``beliefscene.plan/1`` JSON of a plan: rooms in first-visit order, waypoints in visiting order."""
    order = list(result.plan.room_order) + [r for r in result.room_probabilities if r not in result.plan.room_order]
    return {
        "format": PLAN_FORMAT,
        "target": result.target,
        "class": result.target_class,
        "start": _rounded(result.start),
        "start_room": result.start_room,
        "sensing_radius": result.sensing_radius,
        "expected_distance": round(result.plan.expected_distance, 4),
        "observed": result.observed,
        "exact": result.plan.exact,
        "planner": {
            "method": result.plan.method,
            "time_budget_ms": result.plan.time_budget_ms,
            "planning_ms": round(result.plan.planning_ms, 3),
        },
        "informed": result.informed,
        "order": "observed" if result.observed else "minimum-latency" if result.informed else "nearest-sweep",
        "order_check": None
        if result.check is None
        else {
            "chosen": result.check.chosen,
            "omega_weight": result.check.omega_weight,
            "expected_m": {name: round(m, 4) for name, m in result.check.expected_m.items()},
        },
        "connectivity": {
            "source": result.connectivity.source,
            "fallback": result.connectivity.fallback,
            "rules": list(result.connectivity.rules),
            "guessed_portals": sum(p.source in JOIN_RULES for p in result.connectivity.portals),
        },
        "rooms": [
            {
                "id": r,
                "probability": round(result.room_probabilities.get(r, 0.0), 6),
                "type": result.room_types.get(r),
                "name": room_name(r, result.room_types.get(r)),
            }
            for r in order
        ],
        "in_building": {r: round(result.in_building.get(r, 0.0), 6) for r in order},
        "unreachable": list(result.plan.unreachable),
        "unreachable_rooms": [
            {"id": r, "probability": round(result.room_probabilities.get(r, 0.0), 6)} for r in result.plan.unreachable
        ],
        "reachable_probability": round(result.reachable_probability, 6),
        "waypoints": [
            {
                "room": w.room,
                "position": _rounded(w.position),
                "distance": round(w.distance, 4),
                "found_probability": round(w.found_probability, 6),
            }
            for w in result.plan.waypoints
        ],
        "sweep_length": round(result.plan.waypoints[-1].distance, 4) if result.plan.waypoints else 0.0,
        "legs": [
            {
                "from": leg.from_room,
                "to": leg.to_room,
                "distance": round(leg.distance, 4),
                "portals": [
                    {
                        "kind": c.kind,
                        "position": _rounded(c.position),
                        "from": c.from_room,
                        "to": c.to_room,
                        "level_change": c.level_change,
                    }
                    for c in leg.portals
                ],
            }
            for leg in result.legs
        ],
        "legs_listed": LEGS_LISTED,
        "target_reading": None if result.reading is None else result.reading.to_dict(),
        "coverage": {
            "searched": list(result.searched),
            "walked_positions": result.walked,
            "detection_probability": result.detection_probability,
        },
    }


def room_name(room_id: str, room_type: str | None) -> str:
    """A room as a robot or a person says it: ``"bathroom r3"`` (its type and id), or the id alone."""
    return room_id if not room_type else f"{room_type.replace('_', ' ')} {room_id}"
