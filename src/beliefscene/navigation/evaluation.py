"""Evaluate building searches on real buildings: distance until found, for the planner and every baseline.

An episode is (building, target class present in it, start room, hiding seed): every instance of the
target is removed from the graph and a third of the other objects (``HIDDEN_SHARE``, each on its own,
seeded) are dropped as unseen. The robot finds the target when a waypoint of the instance's room comes
within the sensing radius of its footprint (XY; walls block the view, so a waypoint of another room sees
nothing). Every method plans on the same episode and travel model:

- ``planner``: room presence from the evidence (rooms independent: ``planner.plan_independent``), the
  model's in-room maps, the exact minimum-latency order, checked against ``planner-even`` and
  ``latency-ontology`` (``hedging.check_orders``, as ``navigation.search`` plans);
- ``ontology``: rooms by Omega[room type, class], no distance (VLFM / L3MVN style), even in-room spots;
- ``nearest``: nearest room first (an explorer's tour), even in-room spots;
- ``greedy``: next room by Omega / distance, even in-room spots;
- ``latency-ontology``: the exact minimum-latency order on Omega, even in-room spots (the planner's
  order without the evidence and the model);
- ``greedy-evidence``: greedy probability / distance on the planner's own beliefs (what the order adds);
- ``planner-even``: the planner with even in-room spots (what the model's in-room maps add);
- ``random``: a random room order, seeded per episode, even in-room spots;
- ``oracle``: the shortest walk until an instance is seen (into its room, then straight towards it until
  within the sensing radius of its footprint): no method walks less.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import ObjectNode, Room, SceneGraph, Vec3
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
from beliefscene.navigation.hedging import check_orders, hedge
from beliefscene.navigation.planner import Plan, RoomBelief, plan_independent, plan_rooms
from beliefscene.navigation.portals import Connectivity
from beliefscene.navigation.search import SENSING_RADIUS_M
from beliefscene.navigation.targets import NOT_TARGETS
from beliefscene.navigation.travel import TravelModel

HIDDEN_SHARE = 1 / 3
"""Share of the other objects an episode drops as unseen (the proposal protocol's third)."""
METHODS = (
    "planner", "ontology", "nearest", "greedy", "latency-ontology", "greedy-evidence", "planner-even", "random",
    "oracle",
)  # fmt: skip
ABLATIONS = ("greedy-evidence", "planner-even")
"""Variants of the planner, not baselines: they are left out of ``best_baseline``."""
CURVE_MAX_M = 60.0
"""Success-vs-distance curves are integrated over [0, CURVE_MAX_M] metres (area 1: found at once)."""
BOOTSTRAP = 1000


@dataclass(frozen=True)
class Building:
    """A building to evaluate on: its scene graph and its connectivity."""

    scene: SceneGraph
    connectivity: Connectivity


@dataclass(frozen=True)
class Outcome:
    """One method on one episode: metres until found (inf: not found), the oracle's, rooms entered,
    whether the first room searched held the target, planning time."""

    building: str
    target: str
    start_room: str
    distance: float
    oracle: float
    rooms_entered: int
    first_room_right: bool
    planning_ms: float


def footprint_distances(points: NDArray[np.float64], obj: ObjectNode) -> NDArray[np.float64]:
    """XY distances ``[n]`` (metres) from ``points`` ``[n, >=2]`` to an object's oriented footprint (its
    position without a size)."""
    half = (0.0, 0.0) if obj.size is None else (abs(obj.size[0]) / 2, abs(obj.size[1]) / 2)
    cos, sin = math.cos(obj.yaw), math.sin(obj.yaw)
    x, y = points[:, 0] - obj.position[0], points[:, 1] - obj.position[1]
    u, v = cos * x + sin * y, -sin * x + cos * y  # the points in the object's frame
    return np.hypot(np.maximum(np.abs(u) - half[0], 0.0), np.maximum(np.abs(v) - half[1], 0.0))


def _footprint_distance(point: Vec3, obj: ObjectNode) -> float:
    """``footprint_distances`` of one point."""
    return float(footprint_distances(np.asarray([point[:2]], np.float64), obj)[0])


def episode_scene(scene: SceneGraph, target: str, rng: np.random.Generator) -> SceneGraph:
    """The graph the robot has: every ``target`` instance removed, each other object dropped with
    probability ``HIDDEN_SHARE``."""
    rooms = []
    for room in scene.rooms:
        kept = tuple(o for o in room.objects if o.class_name != target and rng.random() >= HIDDEN_SHARE)
        rooms.append(replace(room, objects=kept, blind=()))
    return replace(scene, rooms=tuple(rooms))


def _oracle(
    start: Vec3,
    start_room: str,
    instances: Sequence[tuple[ObjectNode, str]],
    travel: TravelModel,
    connectivity: Connectivity,
    radius: float,
) -> float:
    """Metres of the shortest walk from ``start`` until an instance is seen (inf: none can be): a walk into a
    room enters it at a portal end (or starts there) and the rest is a straight line, so the least is
    ``min over entries e of travel(start, e) + max(footprint distance(e) - radius, 0)``."""
    entries: list[tuple[tuple[Vec3, str], float]] = []  # ((point, room), metres left from there)
    for obj, room in instances:
        ends = [end for p in connectivity.portals for end, r in zip(p.ends, p.rooms, strict=True) if r == room]
        for point in ends + ([start] if room == start_room else []):
            entries.append(((point, room), max(_footprint_distance(point, obj) - radius, 0.0)))
    if not entries:
        return math.inf
    walk = travel.distances([(start, start_room)], [entry for entry, _ in entries])[0]
    return float(np.min(walk + np.array([left for _, left in entries])))


def _score(plan: Plan, instances: Sequence[tuple[ObjectNode, str]], radius: float) -> tuple[float, int, bool]:
    """(metres until the first waypoint within ``radius`` of an instance in its room, rooms entered by then,
    whether the first room searched holds an instance); inf metres when no waypoint sees one."""
    rooms_with = {room for _, room in instances}
    entered: list[str] = []
    for waypoint in plan.waypoints:
        if not entered or entered[-1] != waypoint.room:
            entered.append(waypoint.room)
        if any(room == waypoint.room and _footprint_distance(waypoint.position, obj) <= radius
               for obj, room in instances):  # fmt: skip
            return (
                waypoint.distance,
                len(dict.fromkeys(entered)),
                bool(plan.room_order) and plan.room_order[0] in rooms_with,
            )
    first = bool(plan.room_order) and plan.room_order[0] in rooms_with
    return math.inf, len(dict.fromkeys(entered)), first


def _episode_seed(seed: int, target: str, start_room: int) -> int:
    """The seed of an episode's random room order: another order for each hiding seed, target and start room
    (index in the scene)."""
    return int(np.random.default_rng([seed, CLASSES.index(target), 2, start_room]).integers(2**31))


def _start(room: Any) -> Vec3:
    low, high = room.bounds.min, room.bounds.max
    return ((low[0] + high[0]) / 2, (low[1] + high[1]) / 2, low[2])


def target_classes(scene: SceneGraph) -> list[str]:
    """The classes an episode may seek in a building: those it holds, doors and windows aside."""
    return sorted(
        {c for room in scene.rooms for o in room.objects if (c := o.class_name) in CLASSES} - set(NOT_TARGETS)
    )


def episode_count(scene: SceneGraph, seeds: int, starts_per_target: int | None) -> int:
    """How many (target, seed, start room) episodes ``evaluate_building`` runs."""
    starts = len(scene.rooms) if starts_per_target is None else min(starts_per_target, len(scene.rooms))
    return len(target_classes(scene)) * seeds * starts


def start_rooms(scene: SceneGraph, seed: int, target: str, starts_per_target: int | None) -> list[Room]:
    """The start rooms of ``target``'s episodes under hiding seed ``seed``: every room (None), else a seeded
    sample of ``starts_per_target`` of them, in scene order."""
    rooms = list(scene.rooms)
    if starts_per_target is None or starts_per_target >= len(rooms):
        return rooms
    picks = np.random.default_rng([seed, CLASSES.index(target), 1]).choice(len(rooms), starts_per_target, replace=False)
    return [rooms[i] for i in sorted(picks)]


def evaluate_building(
    building: Building,
    predictor: SearchMapPredictor,
    ontology: OntologyLike,
    seeds: Iterable[int] = (0,),
    sensing_radius: float = SENSING_RADIUS_M,
    starts_per_target: int | None = None,
    progress: Callable[[], None] | None = None,
) -> dict[str, list[Outcome]]:
    """Every method's outcomes on every episode of one building (``starts_per_target``: a seeded sample of
    start rooms per target and seed; None: every room)."""
    scene = building.scene
    travel = TravelModel(scene, building.connectivity)
    targets = target_classes(scene)
    outcomes: dict[str, list[Outcome]] = {name: [] for name in METHODS}
    for seed in seeds:
        for target in targets:
            rng = np.random.default_rng([seed, CLASSES.index(target)])
            seen = episode_scene(scene, target, rng)
            instances = [(o, room.id) for room in scene.rooms for o in room.objects if o.class_name == target]
            began = time.perf_counter()
            presence_of = partial(presence_probabilities, target=target, ontology=ontology)
            hedged = hedge(seen, presence_of, search_maps(seen, target, predictor), ontology)  # navigation.hedging
            evidence, maps = hedged.planning, hedged.maps
            model_beliefs = room_beliefs(seen, evidence, maps, sensing_radius, predictor.grid, half_size(target))
            belief_ms = (time.perf_counter() - began) * 1000.0
            even = room_beliefs(seen, evidence, None, sensing_radius, predictor.grid, half_size(target))
            prior = with_shares(even, ontology_probabilities(seen, target, ontology))
            for room in start_rooms(scene, seed, target, starts_per_target):
                start = _start(room)
                oracle = _oracle(start, room.id, instances, travel, building.connectivity, sensing_radius)
                episode = _episode_seed(seed, target, scene.rooms.index(room))
                runs: dict[str, tuple[list[RoomBelief], str]] = {
                    "planner": (model_beliefs, "optimal"),
                    "ontology": (prior, "probability"),
                    "nearest": (prior, "nearest"),
                    "greedy": (prior, "greedy"),
                    "latency-ontology": (prior, "optimal"),
                    "greedy-evidence": (model_beliefs, "greedy"),
                    "planner-even": (even, "optimal"),
                    "random": (prior, "random"),
                }
                for name, (beliefs, order) in runs.items():
                    t0 = time.perf_counter()
                    if name == "planner":  # checked against planner-even and latency-ontology (navigation.hedging)
                        plan = check_orders(start, room.id, evidence, beliefs, even, prior, travel, seed=seed).plan
                    elif name in ("greedy-evidence", "planner-even"):
                        plan = plan_independent(
                            start, room.id, with_presence(beliefs, evidence), travel, order, seed=seed
                        )
                    else:
                        plan = plan_rooms(start, room.id, beliefs, travel, order=order, seed=episode)
                    ms = (time.perf_counter() - t0) * 1000.0 + (
                        belief_ms if name in ("planner", "greedy-evidence", "planner-even") else 0.0
                    )
                    distance, entered, first = _score(plan, instances, sensing_radius)
                    outcomes[name].append(Outcome(scene.id, target, room.id, distance, oracle, entered, first, ms))
                outcomes["oracle"].append(Outcome(scene.id, target, room.id, oracle, oracle, 1, True, 0.0))
                if progress is not None:
                    progress()
    return outcomes


def _interval(values: NDArray[np.float64], rng: np.random.Generator) -> list[float]:
    """95 % bootstrap interval of the mean (of paired differences, when ``values`` are)."""
    if len(values) < 2:
        return [float(values.mean()), float(values.mean())] if len(values) else [math.nan, math.nan]
    means = rng.choice(values, (BOOTSTRAP, len(values)), replace=True).mean(axis=1)
    return [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]


def _walked(outcomes: Sequence[Outcome]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Metres walked ``[episodes]`` (a miss counted at the longest distance found among the reachable
    episodes) and which episodes are reachable (the oracle reaches an instance) ``[episodes]``."""
    distance = np.array([o.distance for o in outcomes], np.float64)
    reachable = np.isfinite(np.array([o.oracle for o in outcomes], np.float64))
    found = np.isfinite(distance) & reachable
    cap = float(distance[found].max()) if found.any() else CURVE_MAX_M
    return np.where(found, distance, cap), reachable


def summarise(outcomes: Sequence[Outcome], seed: int = 0) -> dict[str, Any]:
    """The report entry of one method's outcomes (metres). Episodes whose target no path reaches from the start
    (the oracle's distance is infinite) are counted apart (``unreachable``, their share) and left out of every
    other metric but ``not_found`` (the share of all episodes not found, as before); among the reachable ones
    a miss is counted at the longest distance any of them needed, and in ``not_found_reachable``."""
    if not outcomes:
        return {"episodes": 0}
    walked_all, reachable = _walked(outcomes)
    distance = np.array([o.distance for o in outcomes], np.float64)
    not_found = float(1.0 - (np.isfinite(distance) & reachable).mean())
    kept = [o for o, r in zip(outcomes, reachable, strict=True) if r]
    base = {"episodes": len(outcomes), "unreachable": float(1.0 - reachable.mean()), "not_found": not_found}
    if not kept:
        return {**base, "not_found_reachable": math.nan}
    walked, oracle = walked_all[reachable], np.array([o.oracle for o in kept], np.float64)
    found = np.isfinite(distance[reachable])
    ratio = np.divide(oracle, np.maximum(walked, oracle), out=np.ones_like(walked), where=walked > 0)
    spl = np.where(found, ratio, 0.0)
    grid = np.linspace(0.0, CURVE_MAX_M, 241)
    curve = ((walked[None, :] <= grid[:, None]) & found[None, :]).mean(axis=1)  # P(found within d metres)
    return {
        **base,
        "distance": {"mean": float(walked.mean()), "median": float(np.median(walked)),
                     "p90": float(np.percentile(walked, 90)),
                     "interval95": _interval(walked, np.random.default_rng(seed))},
        "oracle_ratio": float(walked.mean() / oracle.mean()) if oracle.mean() > 0 else 1.0,
        "spl": float(spl.mean()),
        "rooms_entered": float(np.mean([o.rooms_entered for o in kept])),
        "first_room_right": float(np.mean([o.first_room_right for o in kept])),
        "success_auc": float(((curve[1:] + curve[:-1]) / 2 * np.diff(grid)).sum() / CURVE_MAX_M),
        "not_found_reachable": float(1.0 - found.mean()),
        "planning_ms": float(np.mean([o.planning_ms for o in outcomes])),
    }  # fmt: skip


def paired_difference(method: Sequence[Outcome], baseline: Sequence[Outcome], seed: int = 0) -> dict[str, Any]:
    """Planner minus baseline on the same episodes (metres, misses as in ``summarise``; reachable episodes only):
    the mean difference, its 95 % bootstrap interval, the ratio of the means and the episodes paired."""
    if [(o.target, o.start_room) for o in method] != [(o.target, o.start_room) for o in baseline]:
        raise ValueError("paired_difference needs the same episodes, in the same order, for both methods")
    walked, reachable = _walked(method)
    other, _ = _walked(baseline)
    if not reachable.any():
        return {"difference": math.nan, "interval95": [math.nan, math.nan], "ratio": math.nan, "episodes": 0}
    diff = walked[reachable] - other[reachable]
    mean = float(other[reachable].mean())
    return {
        "difference": float(diff.mean()),
        "interval95": _interval(diff, np.random.default_rng(seed)),
        "ratio": float(walked[reachable].mean() / mean) if mean > 0 else math.nan,
        "episodes": int(reachable.sum()),
    }


def report(
    per_building: dict[str, dict[str, list[Outcome]]], sensing_radius: float, seeds: Sequence[int]
) -> dict[str, Any]:
    """The ``evaluate-search`` report: per method, per building and over all buildings (``all``: the mean
    of the per-building means, so every building weighs the same), the best baseline, and per building the
    planner's paired difference to the best baseline over buildings and to the building's own best
    (``planner_vs_best``)."""
    methods: dict[str, Any] = {}
    for name in METHODS:
        buildings = {b: summarise(outcomes[name]) for b, outcomes in per_building.items()}
        means = [s["distance"]["mean"] for s in buildings.values() if "distance" in s]
        pooled = summarise([o for outcomes in per_building.values() for o in outcomes[name]])
        if "distance" in pooled:
            pooled["distance"]["mean_of_buildings"] = float(np.mean(means)) if means else math.nan
        methods[name] = {"all": pooled, "buildings": buildings}
    baselines = [m for m in METHODS if m not in ("planner", "oracle", *ABLATIONS)]

    def overall(m: str) -> float:
        return float(methods[m]["all"].get("distance", {}).get("mean_of_buildings", math.inf))

    best = min(baselines, key=overall)
    versus: dict[str, Any] = {}
    for building, outcomes in per_building.items():

        def mean(m: str, b: str = building) -> float:
            return float(methods[m]["buildings"][b].get("distance", {}).get("mean", math.inf))

        own = min(baselines, key=mean)
        versus[building] = {
            "best_baseline": {"name": best, **paired_difference(outcomes["planner"], outcomes[best])},
            "building_best": {"name": own, **paired_difference(outcomes["planner"], outcomes[own])},
        }
    return {
        "format": "beliefscene.search-report/1",
        "sensing_radius": sensing_radius,
        "seeds": list(seeds),
        "buildings": sorted(per_building),
        "methods": methods,
        "best_baseline": {"name": best, "distance": overall(best)},
        "planner_vs_best": versus,
    }


def _table(rows: list[list[str]]) -> list[str]:
    """Text lines of ``rows`` (the first the header, underlined): the first column left-aligned, the rest
    right-aligned, each as wide as its widest cell."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = [
        "  ".join(
            cell.ljust(w) if i == 0 else cell.rjust(w) for i, (cell, w) in enumerate(zip(row, widths, strict=True))
        )
        for row in rows
    ]
    lines.insert(1, "-" * len(lines[0]))
    return lines


def format_report(result: dict[str, Any]) -> str:
    """The report as text: per method the mean metres until found per building and over buildings (reachable
    episodes), and more; then per building the planner against the best baseline, paired."""
    buildings = result["buildings"]
    head = ["method", *buildings, "mean", "p90", "SPL", "1st room", "not found", "ms"]
    rows = [head]
    for name, entry in result["methods"].items():
        pooled = entry["all"]
        if "distance" not in pooled:
            continue
        rows.append([
            name,
            *(f"{entry['buildings'][b].get('distance', {}).get('mean', math.nan):.2f}" for b in buildings),
            f"{pooled['distance']['mean_of_buildings']:.2f}",
            f"{pooled['distance']['p90']:.2f}",
            f"{pooled['spl']:.3f}",
            f"{pooled['first_room_right']:.2f}",
            f"{pooled['not_found_reachable']:.3f}",
            f"{pooled['planning_ms']:.1f}",
        ])  # fmt: skip
    lines = _table(rows)
    best = result["best_baseline"]
    planner = result["methods"]["planner"]["all"].get("distance", {}).get("mean_of_buildings", math.nan)
    unreachable = result["methods"]["oracle"]["all"].get("unreachable", 0.0)
    lines.append(f"\nmetres until found (mean of the buildings' means, reachable episodes; not found: of those); "
                 f"{unreachable:.1%} of the episodes no path reaches, counted apart; best baseline {best['name']} "
                 f"{best['distance']:.2f} m; planner / best = {planner / best['distance']:.3f}")  # fmt: skip
    lines.append("")
    lines.extend(_paired_lines(result))
    return "\n".join(lines)


def _paired_lines(result: dict[str, Any]) -> list[str]:
    """Per building: the planner, the best baseline over buildings and the building's own best, the paired
    difference with its 95 % interval, the planner's misses and the unreachable episodes."""
    head = ["building", "planner", "best baseline", "planner / best", "paired difference [95 %]",
            "building's best", "planner / it", "not found", "unreachable"]  # fmt: skip
    rows = [head]
    planner, oracle = result["methods"]["planner"]["buildings"], result["methods"]["oracle"]["buildings"]
    for building in result["buildings"]:
        versus = result["planner_vs_best"][building]
        best, own = versus["best_baseline"], versus["building_best"]
        mine = planner[building]
        low, high = best["interval95"]
        base = result["methods"][best["name"]]["buildings"][building].get("distance", {}).get("mean", math.nan)
        rows.append([
            building,
            f"{mine.get('distance', {}).get('mean', math.nan):.2f}",
            f"{best['name']} {base:.2f}",
            f"{best['ratio']:.3f}",
            f"{best['difference']:+.2f} [{low:+.2f}, {high:+.2f}]",
            own["name"],
            f"{own['ratio']:.3f}",
            f"{mine.get('not_found_reachable', math.nan):.3f}",
            f"{oracle[building].get('unreachable', 0.0):.3f}",
        ])  # fmt: skip
    return _table(rows)
