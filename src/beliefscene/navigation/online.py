"""The building search in the robot's loop, evaluated: walk the plan, look, replan on entering each room.

An episode is the offline one (``evaluation``: the same targets, hiding seeds and start rooms; the target's
instances removed and a third of the other objects never seen). The robot knows the rooms, their types and
the connectivity, and at first the objects of its start room only. It walks its plan along the travel
model's shortest walks (straight lines in a room, portal ends between rooms), sampled every
``search.WALK_STEP_M``; a sample sees the objects of its own room within the sensing radius of their
footprint (walls block the view), and the target ends the episode there. On reaching the first spot of
each room it enters, it replans from what it knows:

- ``planner``: ``session.SearchSession`` given the newly seen objects (evidence, room types and in-room
  maps follow from them), the path walked and the rooms searched (covered spots and rooms lowered by
  Bayes' rule), and the rooms not entered yet (``unobserved``: their evidence is their type's prior);
- ``planner-once``: the same planner, planned once from what the start room shows, its plan walked to the
  end (the one-shot search in the same partial knowledge);
- ``nearest``: the nearest room not yet fully covered, even spots;
- ``greedy`` / ``latency-ontology``: Omega[room type, target] lowered by Bayes' rule for what the path
  covered (``search.covered``, ``search.missed``), the greedy order or the exact minimum-latency order;
- ``oracle``: the shortest walk until an instance is seen (``evaluation``).

Metres are the travel model's along the walk (to the sample that saw the target).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import ObjectNode, SceneGraph, Vec3
from beliefscene.navigation.beliefs import OntologyLike, SearchMapPredictor, ontology_probabilities, room_beliefs
from beliefscene.navigation.evaluation import (
    BOOTSTRAP,
    Building,
    Outcome,
    _oracle,
    _start,
    _walked,
    episode_scene,
    footprint_distances,
    paired_difference,
    start_rooms,
    summarise,
    target_classes,
)
from beliefscene.navigation.planner import Plan, RoomBelief, plan_rooms
from beliefscene.navigation.search import SENSING_RADIUS_M, WALK_STEP_M, covered, missed
from beliefscene.navigation.session import SearchSession
from beliefscene.navigation.travel import TravelModel

ONLINE_METHODS = ("planner", "planner-once", "nearest", "greedy", "latency-ontology", "oracle")
REPLANNING_BASELINES = ("nearest", "greedy", "latency-ontology")
"""The baselines the online planner is measured against (``best_replanning_baseline``)."""
DETECTION = 1.0
"""P(seen | within the sensing radius) the methods are told: the evaluation's sensor, as ``evaluation``'s, sees
every object within the radius. (With less, a room covered once keeps a residue that a second look does not
lower, ``search.covered``: the walk can return to it without end.)"""
MAX_REPLANS_PER_ROOM = 3
"""An episode replans at most this many times per room of the building (then walks its last plan out)."""

VIEWS = ("path", "room")
"""``path``: the objects within the sensing radius of the walk (the target's sensing model); ``room``: every
object of a room the walk enters (a camera seeing the furniture across the room; the target still needs
the radius)."""

Segment = tuple[Vec3, Vec3, str | None, float]
"""A straight piece of a walk: from, to (metres), the room it lies in (None: a portal's crossing) and its metres
along the travel model (the XY length; a portal's cost, at least that, for a crossing)."""


@dataclass(frozen=True)
class World:
    """One episode as the world holds it: the objects the robot can see (``episode_scene``), the target's
    instances (object, room id), the travel model, the sensing radius (metres) and the view."""

    scene: SceneGraph
    target: str
    instances: tuple[tuple[ObjectNode, str], ...]
    travel: TravelModel
    radius: float
    view: str = "path"
    """What the robot sees of the objects other than the target (``VIEWS``)."""


@dataclass
class Walker:
    """The robot during an episode: where it is, the metres walked, the path walked ``[n, 3]`` (metres), the
    objects it has seen (room id -> indices into the room's objects), the rooms it walked through and those it
    searched."""

    position: Vec3
    room: str
    distance: float = 0.0
    path: list[Vec3] = field(default_factory=list)
    seen: dict[str, set[int]] = field(default_factory=dict)
    rooms: list[str] = field(default_factory=list)
    searched: list[str] = field(default_factory=list)
    """Rooms whose every spot the walk visited (in the order searched)."""

    def known(self, scene: SceneGraph) -> SceneGraph:
        """``scene`` with only the objects seen so far (every room, its type and box kept)."""
        rooms = tuple(
            replace(r, objects=tuple(o for i, o in enumerate(r.objects) if i in self.seen.get(r.id, ())))
            for r in scene.rooms
        )
        return replace(scene, rooms=rooms)


Replanner = Callable[[Walker], Plan]
"""A method's plan from the walker's position and knowledge."""


def walk_segments(travel: TravelModel, a: Vec3, room_a: str, b: Vec3, room_b: str) -> list[Segment]:
    """The shortest walk from ``a`` to ``b`` as straight pieces, each with its room (``TravelModel.crossings``);
    empty when ``b`` cannot be reached."""
    if room_a == room_b:
        return [(a, b, room_a, math.dist(a[:2], b[:2]))]
    steps = travel.crossings(a, room_a, b, room_b)
    if steps is None:
        return []
    pieces: list[Segment] = []
    here, room = a, room_a
    for portal, backward in steps:
        (near, far), (_, after) = (portal.ends[::-1], portal.rooms[::-1]) if backward else (portal.ends, portal.rooms)
        gap = math.dist(near[:2], far[:2])
        pieces += [(here, near, room, math.dist(here[:2], near[:2])), (near, far, None, max(portal.cost, gap))]
        here, room = far, after
    return [*pieces, (here, b, room, math.dist(here[:2], b[:2]))]


def samples(segments: Sequence[Segment]) -> tuple[NDArray[np.float64], list[str | None], NDArray[np.float64]]:
    """Points every ``WALK_STEP_M`` along ``segments`` (their ends included) ``[n, 3]``, the room of each, and
    the metres along the walk (travel model) to each ``[n]``."""
    points, rooms, along, walked = [], [], [], 0.0
    for a, b, room, metres in segments:
        start, end = np.asarray(a, np.float64), np.asarray(b, np.float64)
        length = float(np.linalg.norm(end[:2] - start[:2]))
        t = np.linspace(0.0, 1.0, max(2, math.ceil(length / WALK_STEP_M) + 1))
        points.append(start + (end - start) * t[:, None])
        rooms += [room] * len(t)
        along.append(walked + metres * t)
        walked += metres
    if not points:
        return np.zeros((0, 3)), [], np.zeros(0)
    return np.concatenate(points), rooms, np.concatenate(along)


def look(world: World, walker: Walker, points: NDArray[np.float64], rooms: Sequence[str | None]) -> int | None:
    """Record the objects seen from ``points`` (each in its room of ``rooms``) and return the index of the first
    point that sees an instance of the target (None: none)."""
    room_of = np.array([r if r is not None else "" for r in rooms], dtype=object)
    for room in dict.fromkeys(r for r in rooms if r is not None):
        here = points[room_of == room]
        seen = walker.seen.setdefault(room, set())
        for i, obj in enumerate(world.scene.room(room).objects):
            if i not in seen and (world.view == "room" or footprint_distances(here, obj).min() <= world.radius):
                seen.add(i)
    hits = [
        np.flatnonzero((room_of == room) & (footprint_distances(points, obj) <= world.radius))
        for obj, room in world.instances
    ]
    first = [int(h[0]) for h in hits if len(h)]
    return min(first) if first else None


def _step(world: World, walker: Walker, to: Vec3, room: str) -> bool:
    """Walk from the walker's position to ``to`` in ``room`` along the travel model, looking; True when the
    target was seen (the walker stops there). An unreachable point is skipped."""
    pieces = walk_segments(world.travel, walker.position, walker.room, to, room)
    points, rooms, along = samples(pieces)
    if not len(points):
        return False
    hit = look(world, walker, points, rooms)
    end = len(points) if hit is None else hit + 1
    walker.rooms.extend(r for r in rooms[:end] if r is not None and (not walker.rooms or walker.rooms[-1] != r))
    walker.distance += float(along[end - 1])
    if hit is None:
        walker.position, walker.room = to, room
        walker.path.extend(b for _, b, _, _ in pieces)  # the corners: the path is straight between them
    return hit is not None


def run_episode(world: World, start: Vec3, start_room: str, replanner: Replanner, replan: bool) -> Outcome:
    """Walk the plans of ``replanner`` from ``start`` until the target is seen (``replan``: a new plan on
    reaching the first spot of each room entered; else the first plan walked to its end). The outcome's
    ``oracle`` is left at 0 (the caller fills it in); ``planning_ms`` is the mean over the plans made."""
    walker = Walker(
        start, start_room, path=[start], seen={start_room: set(range(len(world.scene.room(start_room).objects)))}
    )
    walker.rooms.append(start_room)
    found = look(world, walker, np.asarray([start], np.float64), [start_room]) is not None
    times: list[float] = []
    first_room: str | None = None
    budget = MAX_REPLANS_PER_ROOM * len(world.scene.rooms)
    while not found and budget > 0:
        began = time.perf_counter()
        plan = replanner(walker)
        times.append((time.perf_counter() - began) * 1000.0)
        first_room = first_room or (plan.room_order[0] if plan.room_order else None)
        found, entered = _follow(world, walker, plan, stop_on_entry=replan and budget > 1)
        budget -= 1
        if not entered:
            break  # the plan was walked to its end
    rooms_with = {room for _, room in world.instances}
    distance = walker.distance if found else math.inf
    ms = float(np.mean(times)) if times else 0.0
    rooms = len(dict.fromkeys(walker.rooms))
    return Outcome(world.scene.id, world.target, start_room, distance, 0.0, rooms, first_room in rooms_with, ms)


def _follow(world: World, walker: Walker, plan: Plan, stop_on_entry: bool) -> tuple[bool, bool]:
    """Walk ``plan``'s waypoints from the walker's position: (target seen, stopped on entering a room). A room
    whose waypoints were all walked (its tour: every spot of it) is searched."""
    room, waypoints = walker.room, plan.waypoints
    for k, waypoint in enumerate(waypoints):
        if _step(world, walker, waypoint.position, waypoint.room):
            return True, False
        done = k + 1 == len(waypoints) or waypoints[k + 1].room != waypoint.room
        if done and waypoint.room not in walker.searched:
            walker.searched.append(waypoint.room)
        if waypoint.room != room and stop_on_entry:
            return False, True
        room = waypoint.room
    return False, False


def planner_replanner(
    world: World, start_room: str, predictor: SearchMapPredictor, ontology: OntologyLike, building: Building
) -> Replanner:
    """The planner through a ``SearchSession``: each call gives it the objects seen, the path walked since, the
    rooms searched and those not entered yet (``unobserved``: showing no object says nothing of them), and
    starts it from the walker's position, or from its room (the room's centre) where
    that point lies outside the room's box or in a smaller one (``TravelModel.room_at``)."""
    session = SearchSession(world.scene, world.target, start_room, world.radius, DETECTION,
                            predictor, ontology, building.connectivity)  # fmt: skip
    told = [0]

    def plan(walker: Walker) -> Plan:
        session.observe(walker.known(world.scene), None, walker.path[told[0] :], walker.searched)
        session.unobserved = [r.id for r in world.scene.rooms if r.id not in walker.rooms]
        told[0] = len(walker.path)
        inside = len(walker.path) > 1 and world.travel.room_at(walker.position) == walker.room
        session.start = walker.position if inside else walker.room  # a point another room's box holds: its room
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BeliefSceneWarning)
            return session.search().plan

    return plan


def baseline_replanner(world: World, name: str, prior: Sequence[RoomBelief], omega: NDArray[np.float64]) -> Replanner:
    """A baseline by its own rule (``name`` in ``REPLANNING_BASELINES``): Omega's room shares lowered by Bayes'
    rule for what the walked path covered, even spots; ``nearest`` drops the rooms covered wholly."""
    order = {"nearest": "nearest", "greedy": "greedy", "latency-ontology": "optimal"}[name]

    def plan(walker: Walker) -> Plan:
        beliefs, seen = covered(prior, world.travel, walker.searched, walker.path, world.radius, DETECTION)
        q = missed(omega, seen)
        if name == "nearest":
            q = np.where(seen >= DETECTION * (1 - 1e-9), 0.0, 1.0)
        shares = q / q.sum() if q.sum() > 0 else np.full(len(q), 1.0 / len(q))
        beliefs = [replace(b, probability=float(s)) for b, s in zip(beliefs, shares, strict=True)]
        return plan_rooms(walker.position, walker.room, beliefs, world.travel, order=order)

    return plan


def evaluate_online(
    building: Building,
    predictor: SearchMapPredictor,
    ontology: OntologyLike,
    seeds: Iterable[int] = (0,),
    sensing_radius: float = SENSING_RADIUS_M,
    starts_per_target: int | None = None,
    progress: Callable[[], None] | None = None,
    view: str = "path",
) -> dict[str, list[Outcome]]:
    """Every method of ``ONLINE_METHODS`` on every episode of one building, in the closed loop (the offline
    episodes: ``evaluation.evaluate_building``'s targets, seeds and start rooms), seeing by ``view``."""
    scene = building.scene
    travel = TravelModel(scene, building.connectivity)
    outcomes: dict[str, list[Outcome]] = {name: [] for name in ONLINE_METHODS}
    for seed in seeds:
        for target in target_classes(scene):
            seen = episode_scene(scene, target, np.random.default_rng([seed, CLASSES.index(target)]))
            instances = tuple((o, room.id) for room in scene.rooms for o in room.objects if o.class_name == target)
            world = World(seen, target, instances, travel, sensing_radius, view)
            omega = ontology_probabilities(seen, target, ontology)
            prior = room_beliefs(seen, omega, None, sensing_radius, predictor.grid)
            for room in start_rooms(scene, seed, target, starts_per_target):
                start = _start(room)
                oracle = _oracle(start, room.id, instances, travel, building.connectivity, sensing_radius)
                runs: dict[str, tuple[Replanner, bool]] = {
                    "planner": (planner_replanner(world, room.id, predictor, ontology, building), True),
                    "planner-once": (planner_replanner(world, room.id, predictor, ontology, building), False),
                    **{name: (baseline_replanner(world, name, prior, omega), True) for name in REPLANNING_BASELINES},
                }
                for name, (replanner, replan) in runs.items():
                    outcome = run_episode(world, start, room.id, replanner, replan)
                    outcomes[name].append(replace(outcome, oracle=oracle))
                outcomes["oracle"].append(Outcome(scene.id, target, room.id, oracle, oracle, 1, True, 0.0))
                if progress is not None:
                    progress()
    return outcomes


def _mean_of_buildings(pairs: Sequence[tuple[Sequence[Outcome], Sequence[Outcome]]], seed: int = 0) -> dict[str, Any]:
    """The mean over buildings of each building's mean paired difference (method - baseline, metres, reachable
    episodes), with a 95 % bootstrap interval resampling episodes within each building, and the ratio of the
    means of buildings."""
    diffs, mine, theirs = [], [], []
    for method, baseline in pairs:
        walked, reachable = _walked(method)
        other, _ = _walked(baseline)
        if reachable.any():
            diffs.append(walked[reachable] - other[reachable])
            mine.append(float(walked[reachable].mean()))
            theirs.append(float(other[reachable].mean()))
    if not diffs:
        return {"difference": math.nan, "interval95": [math.nan, math.nan], "ratio": math.nan, "buildings": 0}
    rng = np.random.default_rng(seed)
    means = np.mean([rng.choice(d, (BOOTSTRAP, len(d)), replace=True).mean(axis=1) for d in diffs], axis=0)
    return {
        "difference": float(np.mean([d.mean() for d in diffs])),
        "interval95": [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))],
        "ratio": float(np.mean(mine) / np.mean(theirs)) if np.mean(theirs) > 0 else math.nan,
        "buildings": len(diffs),
    }


def online_report(per_building: dict[str, dict[str, list[Outcome]]], view: str = "path") -> dict[str, Any]:
    """The report's ``online`` section: per method per building and over buildings (``mean_of_buildings``), the
    best replanning baseline, and the online planner paired against the one-shot planner and against that
    baseline, per building and over buildings (the mean of the buildings' paired differences); ``view`` as
    evaluated (``VIEWS``)."""
    methods: dict[str, Any] = {}
    for name in ONLINE_METHODS:
        buildings = {b: summarise(outcomes[name]) for b, outcomes in per_building.items()}
        pooled = summarise([o for outcomes in per_building.values() for o in outcomes[name]])
        means = [s["distance"]["mean"] for s in buildings.values() if "distance" in s]
        if "distance" in pooled:
            pooled["distance"]["mean_of_buildings"] = float(np.mean(means)) if means else math.nan
        methods[name] = {"all": pooled, "buildings": buildings}

    def overall(m: str) -> float:
        return float(methods[m]["all"].get("distance", {}).get("mean_of_buildings", math.inf))

    best = min(REPLANNING_BASELINES, key=overall)
    versus: dict[str, Any] = {}
    for against in ("planner-once", best):
        pairs = [(o["planner"], o[against]) for o in per_building.values()]
        versus["vs_once" if against == "planner-once" else "vs_best"] = {
            "name": against,
            "all": _mean_of_buildings(pairs),
            "buildings": {b: paired_difference(o["planner"], o[against]) for b, o in per_building.items()},
        }
    return {
        "view": view,
        "methods": methods,
        "best_replanning_baseline": {"name": best, "distance": overall(best)},
        "planner_vs_once": versus["vs_once"],
        "planner_vs_best": versus["vs_best"],
    }


def format_online(section: dict[str, Any], buildings: Sequence[str]) -> str:
    """The ``online`` section as text: metres until found per method per building and over buildings, then the
    online planner against the one-shot planner and the best replanning baseline, paired."""
    from beliefscene.navigation.evaluation import _table

    rows = [["closed loop", *buildings, "mean", "SPL", "rooms", "not found", "ms/plan"]]
    for name, entry in section["methods"].items():
        pooled = entry["all"]
        if "distance" in pooled:
            means = (entry["buildings"][b].get("distance", {}).get("mean", math.nan) for b in buildings)
            rows.append([name, *(f"{m:.2f}" for m in means),
                         f"{pooled['distance']['mean_of_buildings']:.2f}", f"{pooled['spl']:.3f}",
                         f"{pooled['rooms_entered']:.1f}", f"{pooled['not_found_reachable']:.3f}",
                         f"{pooled['planning_ms']:.0f}"])  # fmt: skip
    lines = _table(rows)
    once, best = section["planner_vs_once"], section["planner_vs_best"]
    pairs = [["building", "online / once", "online - once [95 %]", f"online / {best['name']}",
              f"online - {best['name']} [95 %]"]]  # fmt: skip
    for name, a, b in [*((n, once["buildings"][n], best["buildings"][n]) for n in buildings),
                       ("mean of buildings", once["all"], best["all"])]:  # fmt: skip
        pairs.append([name, f"{a['ratio']:.3f}", _paired(a), f"{b['ratio']:.3f}", _paired(b)])
    lines += ["", "the online planner, paired (metres; 95 % bootstrap interval)", *_table(pairs)]
    return "\n".join(lines)


def _paired(entry: dict[str, Any]) -> str:
    """``+1.23 [-0.50, +2.96]``: a paired difference and its interval (metres)."""
    low, high = entry["interval95"]
    return f"{entry['difference']:+.2f} [{low:+.2f}, {high:+.2f}]"
