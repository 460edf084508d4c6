"""Evaluating building searches (``navigation.evaluation``, ``beliefscene evaluate-search``): the report on a real
building, the oracle as a lower bound, the statistics on hand-made outcomes, seeing an object, hiding objects."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.core.labels import CLASSES, map_label
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.io.scene_json import save_scene
from beliefscene.navigation import evaluation
from beliefscene.navigation.evaluation import (
    ABLATIONS,
    METHODS,
    Outcome,
    _footprint_distance,
    _oracle,
    _score,
    episode_count,
    episode_scene,
    paired_difference,
    summarise,
)
from beliefscene.navigation.planner import Plan, Waypoint
from beliefscene.navigation.portals import Connectivity, Portal
from beliefscene.navigation.travel import TravelModel

from .conftest import SHARED_DATA

ALLENSVILLE = SHARED_DATA / "gibson3dsg" / "3DSceneGraph_Allensville.npz"
ENTRY_KEYS = {"distance", "oracle_ratio", "spl", "rooms_entered", "first_room_right", "not_found", "planning_ms",
              "episodes", "unreachable", "not_found_reachable"}  # fmt: skip


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[dict[str, Any], dict[str, list[Outcome]]]]:
    """``evaluate-search`` on Allensville (1 seed, 2 starts per target): the report and the outcomes the command
    computed (``evaluate_building`` watched, not replaced)."""
    if not ALLENSVILLE.is_file():
        pytest.skip("../shared/data/gibson3dsg is not present")
    out = tmp_path_factory.mktemp("evaluate") / "report.json"
    seen: dict[str, dict[str, list[Outcome]]] = {}
    real = evaluation.evaluate_building

    def watched(building: evaluation.Building, *args: Any, **kwargs: Any) -> dict[str, list[Outcome]]:
        seen[building.scene.id] = real(building, *args, **kwargs)
        return seen[building.scene.id]

    with pytest.MonkeyPatch.context() as patch, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        patch.setattr(evaluation, "evaluate_building", watched)
        code = main(["evaluate-search", "--data", str(ALLENSVILLE), "--seeds", "1", "--starts", "2", "--out", str(out)])
    assert code == 0
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]  # e.g. no 0 / 0 in the SPL
    yield json.loads(out.read_text()), seen["Allensville"]


def test_the_report_has_every_method_and_metric(evaluated: tuple[dict[str, Any], dict[str, list[Outcome]]]):
    result, outcomes = evaluated
    assert result["format"] == "beliefscene.search-report/1" and result["buildings"] == ["Allensville"]
    assert result["seeds"] == [0] and result["sensing_radius"] == 1.0
    assert set(result["methods"]) == set(METHODS) >= {"planner", "ontology", "nearest", "greedy", "latency-ontology",
                                                      "random", "oracle", *ABLATIONS}  # fmt: skip
    for name, entry in result["methods"].items():
        building = entry["buildings"]["Allensville"]
        assert set(building) >= ENTRY_KEYS and set(entry["all"]) >= ENTRY_KEYS, name
        assert {"mean", "median", "p90"} <= set(building["distance"])
        assert building["episodes"] == len(outcomes[name]) == 22  # 11 classes x 1 seed x 2 starts
        assert 0.0 <= building["spl"] <= 1.0 and 0.0 <= building["first_room_right"] <= 1.0
        assert building["distance"]["mean"] == pytest.approx(np.mean([o.distance for o in outcomes[name]]))
    assert result["methods"]["planner"]["buildings"]["Allensville"]["not_found"] == 0.0  # every room is reachable
    oracle = result["methods"]["oracle"]["buildings"]["Allensville"]
    assert oracle["spl"] == 1.0 and oracle["oracle_ratio"] == pytest.approx(1.0)
    best = result["best_baseline"]
    baselines = [m for m in METHODS if m not in ("planner", "oracle", *ABLATIONS)]
    assert best["name"] in baselines and best["name"] not in ("planner", "oracle", *ABLATIONS)
    means = {m: result["methods"][m]["all"]["distance"]["mean_of_buildings"] for m in baselines}
    assert best["distance"] == min(means.values()) == means[best["name"]]
    versus = result["planner_vs_best"]["Allensville"]
    assert versus["best_baseline"]["name"] == best["name"] and versus["building_best"]["name"] in baselines
    for entry in versus.values():
        means = {m: result["methods"][m]["buildings"]["Allensville"]["distance"]["mean"] for m in METHODS}
        planner, other = means["planner"], means[entry["name"]]
        assert entry["difference"] == pytest.approx(planner - other) and entry["episodes"] == 22
        assert entry["interval95"][0] <= entry["difference"] <= entry["interval95"][1]
        assert entry["ratio"] == pytest.approx(planner / other)


def test_the_report_measures_room_calibration(evaluated: tuple[dict[str, Any], dict[str, list[Outcome]]]):
    calibration = evaluated[0]["room_calibration"]  # navigation.room_calibration: every room of every episode
    assert calibration["raw"]["all"]["claims"] == calibration["calibrated"]["all"]["claims"] == 11 * 11
    assert 0.0 <= calibration["calibrated"]["all"]["ece"] <= 1.0 and "kitchen" in calibration["raw"]["room_types"]


def test_the_oracle_walks_no_more_than_any_method(evaluated: tuple[dict[str, Any], dict[str, list[Outcome]]]):
    _, outcomes = evaluated
    episodes = [(o.target, o.start_room) for o in outcomes["oracle"]]
    assert len(set(episodes)) == len(episodes) == 22
    for name in METHODS:
        assert [(o.target, o.start_room) for o in outcomes[name]] == episodes, name  # the same episodes, in order
        for method, oracle in zip(outcomes[name], outcomes["oracle"], strict=True):
            assert method.oracle == oracle.distance and math.isfinite(method.distance)
            assert method.distance >= oracle.distance - 1e-9, (name, method)


def test_episodes_are_every_class_held_times_seeds_and_starts(gibson_scene: Callable[[str], SceneGraph]):
    scene = gibson_scene("Allensville")
    classes = evaluation.target_classes(scene)
    assert len(classes) == 11 and "door" not in classes and "towel" not in classes and "bed" in classes
    assert episode_count(scene, 1, 2) == 22 and episode_count(scene, 3, None) == 11 * 3 * len(scene.rooms)


# --- the statistics ------------------------------------------------------------------------------------------


def _outcomes(distances: list[float], oracles: list[float]) -> list[Outcome]:
    return [Outcome("b", "bed", f"r{k}", d, o, 1 + k, k % 2 == 0, 10.0 * k)
            for k, (d, o) in enumerate(zip(distances, oracles, strict=True))]  # fmt: skip


def test_summarise_by_hand():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a start next to the object (0 m, oracle 0 m) is no 0 / 0
        s = summarise(_outcomes([0.0, 2.0, 4.0, 6.0], [0.0, 1.0, 4.0, 3.0]))
    assert s["episodes"] == 4 and s["not_found"] == 0.0
    assert (s["distance"]["mean"], s["distance"]["median"]) == (3.0, 3.0)
    assert s["distance"]["p90"] == pytest.approx(5.4)  # 4 + 0.7 * (6 - 4)
    assert s["spl"] == pytest.approx((1.0 + 0.5 + 1.0 + 0.5) / 4)
    assert s["oracle_ratio"] == pytest.approx(3.0 / 2.0)
    assert s["rooms_entered"] == 2.5 and s["first_room_right"] == 0.5 and s["planning_ms"] == 15.0
    assert s["success_auc"] == pytest.approx(1 - 3.0 / 60, abs=0.25 / 60)  # found within d: 1 - mean / 60


def test_summarise_counts_a_miss_at_the_longest_distance_found():
    s = summarise(_outcomes([1.0, math.inf, 3.0], [1.0, 2.0, 1.5]))
    assert s["not_found"] == pytest.approx(1 / 3)
    assert s["distance"]["mean"] == pytest.approx(7 / 3) and s["distance"]["median"] == 3.0
    assert s["distance"]["p90"] == 3.0
    assert s["spl"] == pytest.approx((1.0 + 0.0 + 0.5) / 3)  # a miss scores 0
    assert s["oracle_ratio"] == pytest.approx((7 / 3) / 1.5)
    assert summarise([]) == {"episodes": 0}


def test_episodes_no_path_reaches_are_counted_apart():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no inf / inf
        s = summarise(_outcomes([1.0, math.inf, 3.0, math.inf], [1.0, math.inf, 1.5, 2.0]))
    assert (s["episodes"], s["unreachable"], s["not_found"]) == (4, 0.25, 0.5)  # the unreachable one is not found
    assert s["not_found_reachable"] == pytest.approx(1 / 3)  # of the three reachable episodes, one missed
    assert s["distance"]["mean"] == pytest.approx(7 / 3)  # 1, 3 and the miss at 3: the unreachable one left out
    assert s["oracle_ratio"] == pytest.approx((7 / 3) / 1.5) and math.isfinite(s["oracle_ratio"])
    nowhere = summarise(_outcomes([math.inf], [math.inf]))
    assert (nowhere["unreachable"], nowhere["not_found"]) == (1.0, 1.0) and "distance" not in nowhere


def test_the_paired_difference_by_hand():
    planner = _outcomes([1.0, 2.0, math.inf, 5.0], [1.0, 1.0, 1.0, math.inf])
    baseline = _outcomes([2.0, 4.0, 3.0, 9.0], [1.0, 1.0, 1.0, math.inf])
    paired = paired_difference(planner, baseline)
    assert paired["episodes"] == 3  # the last episode is unreachable
    assert paired["difference"] == pytest.approx(((1 - 2) + (2 - 4) + (2 - 3)) / 3)  # the miss at the longest found, 2
    assert paired["ratio"] == pytest.approx((5 / 3) / 3.0)
    low, high = paired["interval95"]
    assert -2.0 <= low <= paired["difference"] <= high <= -1.0
    with pytest.raises(ValueError, match="same episodes"):
        paired_difference(planner, baseline[::-1])


# --- seeing the target, the oracle ----------------------------------------------------------------------------


def test_footprint_distance_of_a_rotated_box():
    long = ObjectNode("t", "table", (1.0, 2.0, 0.4), (2.0, 1.0, 0.8), yaw=math.pi / 2)  # 2 m along y once turned
    assert _footprint_distance((1.0, 4.0, 0.0), long) == pytest.approx(1.0)
    assert _footprint_distance((3.0, 2.0, 0.0), long) == pytest.approx(1.5)
    assert _footprint_distance((1.0 + 0.5 + 3.0, 2.0 + 1.0 + 4.0, 0.0), long) == pytest.approx(5.0)
    assert _footprint_distance((1.4, 2.9, 0.0), long) == 0.0  # inside
    diamond = ObjectNode("c", "cabinet", (0.0, 0.0, 0.0), (2.0, 2.0, 1.0), yaw=math.pi / 4)
    assert _footprint_distance((3.0, 0.0, 0.0), diamond) == pytest.approx(3.0 - math.sqrt(2))  # to the corner
    point = ObjectNode("p", "plant", (0.0, 0.0, 0.0))
    assert _footprint_distance((3.0, 4.0, 1.0), point) == pytest.approx(5.0)


def _two_rooms() -> tuple[SceneGraph, Connectivity, ObjectNode]:
    """r0 [0, 4] x [0, 3] and r1 [4, 7] x [0, 3], a door at (4, 2.5); a 0.4 m box in r1 at (4.5, 1), near the wall."""
    box = ObjectNode("b", "box", (4.5, 1.0, 0.2), (0.4, 0.4, 0.4))
    rooms = (Room("r0", Bounds((0, 0, 0), (4, 3, 2.5))), Room("r1", Bounds((4, 0, 0), (7, 3, 2.5)), objects=(box,)))
    door = Portal(("r0", "r1"), ((4.0, 2.5, 0.0), (4.0, 2.5, 0.0)), "door")
    return SceneGraph("two", rooms), Connectivity((door,), "test", False), box


def test_an_object_is_seen_from_its_own_room_only():
    _, _, box = _two_rooms()
    across = Waypoint("r0", (3.6, 1.0, 0.0), 1.0, 0.5)  # 0.9 m from the box, through the wall
    inside = Waypoint("r1", (5.0, 2.0, 0.0), 4.0, 1.0)
    plan = Plan((across, inside), 2.5, ("r0", "r1"), True, (), 1.0)
    assert _score(plan, [(box, "r1")], 1.0) == (4.0, 2, False)
    assert _score(plan, [(box, "r0")], 1.0) == (1.0, 1, True)  # were it in r0, the first waypoint would see it
    assert _score(plan, [(box, "r1")], 0.1) == (math.inf, 2, False)


def test_the_oracle_by_hand():
    scene, connectivity, box = _two_rooms()
    travel, instances = TravelModel(scene, connectivity), [(box, "r1")]
    to_door = math.dist((1.0, 2.5), (4.0, 2.5))  # then from the door towards the box, until 1 m off it
    beyond = math.hypot(0.5 - 0.2, 1.5 - 0.2) - 1.0
    assert _oracle((1.0, 2.5, 0.0), "r0", instances, travel, connectivity, 1.0) == pytest.approx(to_door + beyond)
    assert _oracle((6.5, 1.0, 0.0), "r1", instances, travel, connectivity, 1.0) == pytest.approx(0.8)  # straight
    assert _oracle((4.5, 2.0, 0.0), "r1", instances, travel, connectivity, 1.0) == 0.0  # seen from the start
    assert _oracle((1.0, 2.5, 0.0), "r0", instances, travel, Connectivity((), "test", False), 1.0) == math.inf


# --- hiding ----------------------------------------------------------------------------------------------------


def test_episode_scene_removes_the_target_and_hides_a_third(gibson_scene: Callable[[str], SceneGraph]):
    scene = gibson_scene("Allensville")
    count = scene.num_objects
    vases = sum(map_label(o.label) == "vase" for room in scene.rooms for o in room.objects)
    seen = episode_scene(scene, "vase", np.random.default_rng([0, CLASSES.index("vase")]))
    assert scene.num_objects == count  # the input is not changed
    assert [r.id for r in seen.rooms] == [r.id for r in scene.rooms] and all(not r.blind for r in seen.rooms)
    assert [r.bounds for r in seen.rooms] == [r.bounds for r in scene.rooms]
    assert not any(map_label(o.label) == "vase" for room in seen.rooms for o in room.objects)
    others = count - vases
    assert (vases, others, seen.num_objects) == (9, 24, 18)  # 18 of 24 kept with this seed
    for room, full in zip(seen.rooms, scene.rooms, strict=True):
        assert all(o in full.objects for o in room.objects)
    again = episode_scene(scene, "vase", np.random.default_rng([0, CLASSES.index("vase")]))
    assert again == seen
    kept = [episode_scene(scene, "vase", np.random.default_rng(s)).num_objects / others for s in range(100)]
    assert np.mean(kept) == pytest.approx(2 / 3, abs=0.05)


def test_a_building_without_episodes_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    empty = tmp_path / "empty.json"
    save_scene(SceneGraph("empty", (Room("r0", Bounds((0, 0, 0), (4, 4, 2.5)), "bedroom"),), source="test"), empty)
    out = tmp_path / "report.json"
    for extra, message in [
        ([], f"error: {empty}: no object of a class to search for in the building: no episodes\n"),
        (["--connectivity", "a.yaml", "b.yaml"], "error: --connectivity names 2 files for 1 buildings\n"),
    ]:
        assert main(["evaluate-search", "--data", str(empty), *extra, "--seeds", "1", "--out", str(out)]) == 2
        assert capsys.readouterr().err == message and not out.exists()
