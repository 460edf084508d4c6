"""The search in the robot's loop, evaluated (``navigation.online``): walking a plan through doors, seeing only
within the sensing radius and never through a wall, replanning after a miss, the closed-loop report."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from beliefscene.cli.main import main
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import ObjectNode, Room, SceneGraph
from beliefscene.io.scene_json import save_scene
from beliefscene.learning import inference
from beliefscene.navigation import online
from beliefscene.navigation.evaluation import Building
from beliefscene.navigation.online import (
    ONLINE_METHODS,
    Walker,
    World,
    evaluate_online,
    format_online,
    look,
    online_report,
    planner_replanner,
    run_episode,
    samples,
    walk_segments,
)
from beliefscene.navigation.planner import Plan
from beliefscene.navigation.portals import Connectivity, Portal
from beliefscene.navigation.travel import TravelModel
from beliefscene.ontology import default_ontology

from .conftest import box


class EvenMaps:
    """A stand-in model: even in-room maps (the planner's evidence and order are what is tested)."""

    grid, classes = 16, CLASSES

    def predict_scene_search(self, scene: SceneGraph, columns: Sequence[int]) -> NDArray[np.float32]:
        return np.ones((len(scene.rooms), len(columns), self.grid, self.grid), np.float32)


def _obj(name: str, x: float, y: float) -> ObjectNode:
    return ObjectNode(f"{name}-{x}-{y}", name, (x, y, 0.5), (0.4, 0.4, 0.4))


@pytest.fixture(scope="module")
def star() -> Building:
    """A hallway r0 (4 m x 4 m) with a door to each of a bedroom r1 (east, the towel in its far corner), a
    bathroom r2 (north, sink and toilet, no towel) and a kitchen r3 (west)."""
    rooms = (
        Room("r0", box(0, 0, 4, 4), "hallway"),
        Room("r1", box(4, 0, 8, 4), "bedroom", objects=(_obj("bed", 6, 2), _obj("towel", 7.6, 3.6))),
        Room("r2", box(0, 4, 4, 8), "bathroom", objects=(_obj("sink", 1, 7), _obj("toilet", 3, 7))),
        Room("r3", box(-4, 0, 0, 4), "kitchen", objects=(_obj("refrigerator", -3, 1), _obj("oven", -1, 3.5))),
    )
    doors = [(("r0", "r1"), (4.0, 2.0)), (("r0", "r2"), (2.0, 4.0)), (("r0", "r3"), (0.0, 2.0))]
    portals = tuple(Portal(r, ((x, y, 0.0), (x, y, 0.0)), "door") for r, (x, y) in doors)
    scene = SceneGraph("star", rooms, source="gibson", edges=tuple(r for r, _ in doors))
    return Building(scene, Connectivity(portals, "dsg", False))


def _world(building: Building, target: str) -> World:
    scene = building.scene
    instances = tuple((o, r.id) for r in scene.rooms for o in r.objects if o.class_name == target)
    seen = SceneGraph(scene.id, tuple(Room(r.id, r.bounds, r.type, objects=tuple(o for o in r.objects
                      if o.class_name != target)) for r in scene.rooms), scene.source, scene.edges)  # fmt: skip
    return World(seen, target, instances, TravelModel(scene, building.connectivity), 1.0)


def test_a_walk_goes_through_the_door_and_sees_nothing_through_a_wall(star: Building):
    world = _world(star, "towel")
    pieces = walk_segments(world.travel, (3.5, 3.5, 0.0), "r0", (3.5, 5.0, 0.0), "r2")
    assert [piece[2] for piece in pieces] == ["r0", None, "r2"]
    assert pieces[0][1] == (2.0, 4.0, 0.0)  # via r0-r2's door
    walker = Walker((3.5, 3.5, 0.0), "r0")
    points, rooms, along = samples(pieces)
    assert along[-1] == pytest.approx(math.dist((3.5, 3.5), (2, 4)) + math.dist((2, 4), (3.5, 5)))
    assert look(world, walker, points, rooms) is None
    assert walker.seen == {"r0": set(), "r2": set()}  # the sink (1, 7), toilet (3, 7): over 1 m from the walk
    # 0.4 m from the bed's footprint, through the r0 | r1 wall: unseen from r0, seen from r1
    assert look(world, walker, np.array([[3.8, 2.0, 0.0]]), ["r0"]) is None and "r1" not in walker.seen
    look(world, walker, np.array([[4.2, 2.0, 0.0]]), ["r1"])
    assert walker.seen["r1"] == set()  # 1.6 m: too far
    look(world, walker, np.array([[5.0, 2.0, 0.0]]), ["r1"])
    assert walker.seen["r1"] == {0}
    assert look(world, walker, np.array([[7.0, 3.0, 0.0]]), ["r1"]) == 0  # the towel, within 1 m
    camera = Walker((3.5, 3.5, 0.0), "r0")  # the room view: all of a room entered, but the target needs 1 m
    assert look(dataclasses.replace(world, view="room"), camera, points, rooms) is None
    assert camera.seen == {"r0": set(), "r2": {0, 1}}


def test_the_closed_loop_finds_the_target_and_reroutes_after_a_miss(star: Building):
    """The bathroom first (a towel's likeliest room), a miss there, then the rest: the plan after the miss puts
    the bathroom last; the closed loop never walks more than the one-shot plan's full sweep."""
    world = _world(star, "towel")
    start = (2.0, 2.0, 0.0)
    ontology = default_ontology()
    plans: list[Plan] = []
    inner = planner_replanner(world, "r0", EvenMaps(), ontology, star)

    def recorded(walker: Walker) -> Plan:
        plans.append(inner(walker))
        return plans[-1]

    outcome = run_episode(world, start, "r0", recorded, replan=True)
    first = [r for r in plans[0].room_order if r != "r0"]
    assert first[0] == "r2"
    assert math.isfinite(outcome.distance) and outcome.rooms_entered >= 3
    assert len(plans) >= 2 and plans[-1].room_order.index("r1") < plans[-1].room_order.index("r2")
    sweep = planner_replanner(world, "r0", EvenMaps(), ontology, star)(Walker(start, "r0", path=[start]))
    assert outcome.distance <= sweep.waypoints[-1].distance
    once = run_episode(world, start, "r0", planner_replanner(world, "r0", EvenMaps(), ontology, star), replan=False)
    assert math.isfinite(once.distance)


def test_the_closed_loop_report_pairs_online_with_one_shot(star: Building, monkeypatch: pytest.MonkeyPatch):
    """Every method finds every target of the star (its towel, bed and toilet), no nearer than the oracle; the
    report pairs the online planner with the one-shot one and the best replanning baseline."""
    monkeypatch.setattr(online, "episode_scene", lambda scene, target, rng: _world(star, target).scene)
    outcomes = evaluate_online(star, EvenMaps(), default_ontology(), starts_per_target=2)
    assert set(outcomes) == set(ONLINE_METHODS)
    for name, found in outcomes.items():
        assert len(found) == 2 * 6  # 2 starts for each of the 6 classes
        assert all(o.oracle - 1e-6 <= o.distance < math.inf for o in found), name
    section = online_report({"star": outcomes})
    assert section["planner_vs_once"]["name"] == "planner-once"
    assert section["best_replanning_baseline"]["name"] in online.REPLANNING_BASELINES
    entry = section["planner_vs_once"]["all"]
    assert entry["buildings"] == 1 and entry["interval95"][0] <= entry["difference"] <= entry["interval95"][1]
    text = format_online(section, ["star"])
    assert "planner-once" in text and "mean of buildings" in text


def test_evaluate_search_online_writes_and_prints_the_closed_loop(
    star: Building, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
):
    monkeypatch.setattr(inference, "load_run", lambda _run: EvenMaps())
    scene, out = tmp_path / "star.json", tmp_path / "report.json"
    save_scene(star.scene, scene)
    args = ["evaluate-search", "--data", str(scene), "--seeds", "1", "--starts", "1", "--out", str(out)]
    assert main([*args, "--online", "--online-view", "room"]) == 0  # warns: doors guessed from touching boxes
    section = json.loads(out.read_text())["online"]
    assert section["view"] == "room" and set(section["methods"]) == set(ONLINE_METHODS)
    assert section["methods"]["planner"]["all"]["episodes"] == 6  # the offline episodes: 6 classes, 1 start
    assert "closed loop" in capsys.readouterr().out
    assert main(args) == 0 and "online" not in json.loads(out.read_text())


def test_a_room_not_looked_into_claims_its_types_prior(star: Building):
    """An empty bathroom the robot has not entered says nothing: its towel presence is the type's prior, above
    the claim for a bathroom seen to show nothing (two thirds of its objects taken as seen)."""
    from beliefscene.navigation.beliefs import presence_probabilities

    scene = _world(star, "towel").scene
    empty = SceneGraph(scene.id, tuple(dataclasses.replace(r, objects=()) for r in scene.rooms), scene.source)
    ontology = default_ontology()
    seen = presence_probabilities(empty, "towel", ontology)
    blind = presence_probabilities(empty, "towel", ontology, unobserved=["r2"])
    assert blind[2] > seen[2] and np.delete(blind, 2) == pytest.approx(np.delete(seen, 2))
