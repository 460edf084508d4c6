"""A search in the robot's loop: plan, walk, look, miss, see new objects, plan again.

``SearchSession(scene, target, start)`` holds what the robot has learnt since the search began: the newest
scene graph (new objects change the evidence, the room types and the in-room maps), its position, the path
it walked and the rooms it searched. ``plan()`` plans from the current position with everything covered
so far lowered by Bayes' rule under the sensing model:

- the robot sees the target with probability ``detection`` (default ``search.DETECTION_PROBABILITY`` = 0.9)
  when it lies within ``sensing_radius`` (XY) of where the robot looked, and never through a wall;
- a room given as searched is covered wholly; otherwise a spot of a room is covered when a point of the walked
  path in that room passes within ``sensing_radius`` of it;
- with q the room's P(target in room) and c its covered spot mass (the share of the in-room map covered),
  P(seen | in room) = d c and the room's probability after a miss is ``q' = q (1 - d c) / (1 - q d c)``
  (``search.missed``); inside the room each covered spot's mass is multiplied by ``1 - d`` and renormalised.

A room searched fully with d = 1 drops to 0 and is swept last (the plan still covers every reachable room).
The model and the ontology are loaded once per session.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.navigation.beliefs import OntologyLike, SearchMapPredictor
from beliefscene.navigation.planner import TIME_BUDGET_MS
from beliefscene.navigation.portals import Connectivity
from beliefscene.navigation.search import (
    DETECTION_PROBABILITY,
    SENSING_RADIUS_M,
    SearchPlan,
    plan_search,
    plan_to_dict,
)
from beliefscene.navigation.targets import read_target

__all__ = ["MAX_WALKED", "SearchSession", "read_walked"]

MAX_WALKED = 100_000
"""A walked-path file holds at most this many positions."""


def read_walked(path: str | Path) -> list[Vec3]:
    """A walked path from a JSON file: a list of ``[x, y, z]`` positions (metres, finite, in walking order);
    one ``BeliefSceneError`` naming the file and the entry for anything else."""
    from beliefscene.core.files import read_json

    data = read_json(path, "walked-path JSON")
    if not isinstance(data, list):
        raise BeliefSceneError(f"expected a list of [x, y, z] positions, not a {type(data).__name__}", path)
    if len(data) > MAX_WALKED:
        raise BeliefSceneError(f"{len(data)} positions: more than the limit of {MAX_WALKED}", path)
    points: list[Vec3] = []
    for i, entry in enumerate(data):
        ok = isinstance(entry, list) and len(entry) == 3 and all(type(v) in (int, float) for v in entry)
        if not ok or not all(math.isfinite(v) for v in entry):
            shown = repr(entry)[:40]
            raise BeliefSceneError(f"a position is three finite numbers [x, y, z] in metres, not {shown}", path,
                                   f"entry {i}")  # fmt: skip
        points.append((float(entry[0]), float(entry[1]), float(entry[2])))
    return points


class SearchSession:
    """The search for one target in one building, replanned as the robot walks and sees.

    Examples
    --------
    A procedural home (no bench in it), the robot in hallway r0; it searches the first room, the entryway
    r3, sees no bench, and asks again from there:

    >>> from beliefscene.procedural import building_seed, generate_building
    >>> from beliefscene.navigation.session import SearchSession
    >>> session = SearchSession(generate_building(building_seed(2026, 3)), "bench", start="r0")
    >>> first = session.plan()
    >>> first["rooms"][0]["name"], round(first["expected_distance"], 1)
    ('entryway r3', 49.5)
    >>> session.observe(position=(1.5, 1.8, 0.0), walked=[(2.76, 4.17, 0.0), (1.5, 1.8, 0.0)], searched_rooms=["r3"])
    >>> second = session.plan()
    >>> second["rooms"][0]["name"], [r["id"] for r in second["rooms"]][-1]  # r3: P 0.087 -> 0.009, swept last
    ('toilet r9', 'r3')
    """

    def __init__(
        self,
        scene: SceneGraph,
        target: str,
        start: str | Vec3 | None = None,
        sensing_radius: float = SENSING_RADIUS_M,
        detection: float = DETECTION_PROBABILITY,
        predictor: SearchMapPredictor | None = None,
        ontology: OntologyLike | None = None,
        connectivity: Connectivity | str | Path | None = None,
        scene_path: str | Path | None = None,
        time_budget_ms: float = TIME_BUDGET_MS,
    ) -> None:
        """``target`` any label (read once, ``targets.read_target``); ``start`` a room id, a point (metres) or
        None (the first room); the rest as ``search.plan_search``. The shipped model and ontology are loaded
        here when not given."""
        read_target(target)  # an unreadable target fails now, not at the first plan
        if predictor is None:
            from beliefscene.learning.inference import load_run

            predictor = load_run(None)
        if ontology is None:
            from beliefscene.ontology import default_ontology

            ontology = default_ontology()
        self.scene, self.target, self.start = scene, target, start
        self.sensing_radius, self.detection, self.time_budget_ms = sensing_radius, detection, time_budget_ms
        self._predictor, self._ontology = predictor, ontology
        self._given, self._scene_path = connectivity, scene_path
        self._connectivity: Connectivity | None = None  # read from the current graph, once
        self.walked: list[Vec3] = []
        """The walked path so far, ``[n, 3]`` metres (positions in walking order)."""
        self.searched: list[str] = []
        """Room ids searched without a detection, in the order given."""
        self.unobserved: list[str] = []
        """Room ids not looked into yet, whose objects the graph cannot show: their evidence is the prior of
        their type (``search.plan_search``'s ``unobserved``); empty: the graph shows every room."""
        self.last: SearchPlan | None = None
        """The latest plan (``plan()``)."""

    def observe(
        self,
        graph: SceneGraph | None = None,
        position: Vec3 | None = None,
        walked: Sequence[Vec3] | None = None,
        searched_rooms: Sequence[str] = (),
    ) -> None:
        """What the robot learnt since the last call: a newer ``graph`` (replaces the scene: its objects are the
        evidence; the connectivity is read again from it, or from the file given), its
        ``position`` (metres: the next plan starts there; default the walked path's last point), the path it
        ``walked`` since (appended to the path so far) and the rooms it searched fully without a detection."""
        if graph is not None:
            self.scene = graph
            self._connectivity = None
        points = [_point(p) for p in (walked or ())]
        self.walked.extend(points)
        if position is not None:
            self.start = _point(position)
        elif points:
            self.start = points[-1]
        self.searched.extend(r for r in searched_rooms if r not in self.searched)

    def search(self) -> SearchPlan:
        """The plan from the current position given everything observed (``search.plan_search``). Searched rooms
        the current graph no longer has are left out."""
        rooms = {room.id for room in self.scene.rooms}
        self.last = plan_search(
            self.scene,
            self.target,
            self.start,
            self.sensing_radius,
            self._predictor,
            self._ontology,
            self._connectivity or self._given,
            self._scene_path,
            self.time_budget_ms,
            searched=[r for r in self.searched if r in rooms],
            walked=self.walked,
            detection=self.detection,
            unobserved=[r for r in self.unobserved if r in rooms],
        )
        self._connectivity = self.last.connectivity
        return self.last

    def plan(self) -> dict[str, Any]:
        """The ``beliefscene.plan/1`` dictionary of ``search()`` (``search.plan_to_dict``)."""
        return plan_to_dict(self.search())


def _point(value: Sequence[float]) -> Vec3:
    """Three finite floats (metres), or one clear error."""
    try:
        x, y, z = (float(v) for v in value)
    except (TypeError, ValueError):
        raise BeliefSceneError(f"a position is three numbers [x, y, z] in metres, not {value!r}") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise BeliefSceneError(f"position {[x, y, z]} is not a finite point")
    return (x, y, z)
