"""The building search (``navigation.search``, ``beliefscene search``): plans on the four validation buildings, a
spark_dsg graph and hand-written scenes, bad input as one error line, rooms no path reaches, the plan figure."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import beliefscene
from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.labels import map_label
from beliefscene.core.scene import Bounds, Room, SceneGraph
from beliefscene.figures.plan import _route, plot_plan
from beliefscene.io.registry import load_any
from beliefscene.io.scene_json import save_scene
from beliefscene.learning.inference import Predictor, load_run
from beliefscene.navigation.hedging import CHECKED
from beliefscene.navigation.portals import Connectivity, Portal
from beliefscene.navigation.search import PLAN_FORMAT, plan_search, plan_to_dict
from beliefscene.navigation.travel import TravelModel
from scenes import bedroom, house, kitchen

from .conftest import SHARED_DATA

PNG = b"\x89PNG\r\n\x1a\n"
DESIGN_KEYS = {"format", "target", "class", "start", "sensing_radius", "expected_distance", "rooms", "waypoints"}
BUILDINGS = {  # name -> (file under ../shared/data, connectivity source, a class it does not hold)
    "Allensville": ("gibson3dsg/3DSceneGraph_Allensville.npz", "gibson-map", "towel"),
    "Benevolence": ("gibson3dsg/3DSceneGraph_Benevolence.npz", "gibson-map", "towel"),
    "Collierville": ("gibson3dsg/3DSceneGraph_Collierville.npz", "gibson-map", "towel"),
    "17DRP5sb8fy": ("mp3d/17DRP5sb8fy.house", "mp3d-navigation", "vase"),
}


@pytest.fixture(scope="module")
def predictor() -> Predictor:
    """The shipped model, loaded once."""
    return load_run(None)


def _path(name: str) -> Path:
    path = SHARED_DATA / BUILDINGS[name][0]
    if not path.is_file():
        pytest.skip(f"../shared/data/{BUILDINGS[name][0]} is not present")
    return path


def _scene(name: str, gibson_scene: Callable[[str], SceneGraph]) -> SceneGraph:
    """A validation building as loaded (Gibson ones once per session)."""
    path = _path(name)
    if path.suffix == ".npz":
        return gibson_scene(name)
    with pytest.warns(BeliefSceneWarning, match="no category"):  # the house has one object without a category
        return load_any(path)


def _search(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["search", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _check_plan(plan: dict[str, Any], scene: SceneGraph, reachable: set[str] | None = None) -> None:
    """The ``beliefscene.plan/1`` contract (DESIGN section 9) for a searched (not observed) target."""
    reachable = {room.id for room in scene.rooms} if reachable is None else reachable
    assert set(plan) >= DESIGN_KEYS and plan["format"] == PLAN_FORMAT and plan["observed"] is False
    rooms, waypoints = plan["rooms"], plan["waypoints"]
    assert [r["id"] for r in rooms] and {r["id"] for r in rooms} == {room.id for room in scene.rooms}
    assert all(0.0 <= r["probability"] <= 1.0 for r in rooms)  # P(one in this room): rooms are independent
    assert all(0.0 <= r["probability"] <= 1.0 for r in rooms)
    distance = np.array([w["distance"] for w in waypoints])
    found = np.array([w["found_probability"] for w in waypoints])
    assert np.all(np.diff(distance) >= 0) and np.all(np.diff(found) >= 0) and distance[0] >= 0
    assert found[-1] == pytest.approx(1.0, abs=1e-6) and found[0] > 0
    visited = list(dict.fromkeys(w["room"] for w in waypoints))
    assert set(visited) == reachable  # every reachable room is searched ...
    assert [r["id"] for r in rooms][: len(visited)] == visited  # ... and ``rooms`` is in first-visit order
    start = np.array(plan["start"])
    assert scene.room(plan["start_room"]).bounds.contains_xy(start[0], start[1])
    points = np.array([start, *(w["position"] for w in waypoints)])
    legs = np.diff(np.concatenate([[0.0], distance]))
    straight = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1)
    assert np.all(legs >= straight - 1e-3)  # walking is never shorter than the straight line
    for w in waypoints:
        assert scene.room(w["room"]).bounds.contains_xy(w["position"][0], w["position"][1])
    expected = float(np.sum(legs * (1.0 - np.concatenate([[0.0], found[:-1]]))))
    assert plan["expected_distance"] == pytest.approx(expected, abs=1e-2)
    assert 0 < plan["expected_distance"] < distance[-1]
    check = plan["order_check"]  # which checked order the plan is (hedging.check_orders): the least expected
    if plan["informed"]:
        assert check["chosen"] in CHECKED and set(check["expected_m"]) == set(CHECKED)
        assert check["expected_m"][check["chosen"]] == min(check["expected_m"].values())
    else:
        assert check is None


# --- the validation buildings -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILDINGS)
def test_search_on_a_validation_building(
    name: str, gibson_scene: Callable[[str], SceneGraph], tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    path, (_, source, target) = _path(name), BUILDINGS[name]
    scene = _scene(name, gibson_scene)
    labels = [label for room in scene.rooms for o in room.objects for label in (o.label, o.raw_label)]
    assert all(map_label(label) != target for label in labels if label)  # not observed: a real plan is made
    out = tmp_path / "plan.json"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, stdout, err = _search([str(path), "--target", target, "--out", str(out)], capsys)
    assert code == 0 and "error" not in err and f"plan -> {out}" in stdout
    problems = [str(w.message) for w in caught if issubclass(w.category, BeliefSceneWarning)]
    assert all("no category" in m for m in problems), problems  # the house's one object: no guess, no gap
    plan = json.loads(out.read_text())
    assert (plan["target"], plan["class"], plan["start_room"]) == (target, target, scene.rooms[0].id)
    assert plan["connectivity"] == {"source": source, "fallback": False, "rules": [], "guessed_portals": 0}
    assert plan["unreachable"] == plan["unreachable_rooms"] == [] and plan["reachable_probability"] == 1.0
    _check_plan(plan, scene)


@pytest.mark.parametrize("name", BUILDINGS)
def test_an_observed_target_is_the_walk_to_the_nearest_instance(name: str, gibson_scene: Callable[[str], SceneGraph]):
    path, scene = _path(name), _scene(name, gibson_scene)
    sinks = [(o.position, room.id) for room in scene.rooms for o in room.objects if map_label(o.label) == "sink"]
    start = scene.rooms[-1].id
    assert sinks
    result = plan_search(scene, "sink", start=start, scene_path=path)  # no model: nothing to predict
    (waypoint,) = result.plan.waypoints
    assert result.observed and result.target_class == "sink" and result.start_room == start
    assert (waypoint.position, waypoint.room) in sinks and waypoint.found_probability == 1.0
    low, high = scene.room(start).bounds.min, scene.room(start).bounds.max
    centre = ((low[0] + high[0]) / 2, (low[1] + high[1]) / 2, low[2])
    walks = TravelModel(scene, result.connectivity).distances([(centre, start)], sinks)[0]
    assert waypoint.distance == pytest.approx(walks.min()) and result.plan.expected_distance == waypoint.distance
    plan = plan_to_dict(result)
    first = plan["rooms"][0]
    assert plan["observed"] is True and first["id"] == waypoint.room and first["probability"] == 1.0
    assert sum(r["probability"] for r in plan["rooms"]) == 1.0


def test_plan_search_is_public():
    assert "plan_search" in beliefscene.__all__ and beliefscene.plan_search is plan_search


# --- other sources of connectivity ---------------------------------------------------------------------------


def test_a_spark_dsg_graph_is_planned_through_its_room_edges(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    pytest.importorskip("spark_dsg")
    from beliefscene.io.dsg_writer import save_dsg
    from dsg_graphs import hydra_graph

    graph = tmp_path / "graph.sparkdsg"
    save_dsg(hydra_graph(3), graph)
    out = tmp_path / "plan.json"
    code, stdout, _ = _search([str(graph), "--target", "towel", "--out", str(out)], capsys)
    assert code == 0 and "connectivity: dsg" in stdout
    plan = json.loads(out.read_text())
    assert plan["connectivity"] == {"source": "dsg", "fallback": False, "rules": [], "guessed_portals": 0}
    _check_plan(plan, load_any(graph))
    code, _, _ = _search([str(graph), "--target", "fridge", "--start", "R2", "--out", str(out)], capsys)
    plan = json.loads(out.read_text())  # every room holds a fridge: the one in the start room is nearest
    assert code == 0 and plan["observed"] is True and plan["class"] == "refrigerator"
    assert [w["room"] for w in plan["waypoints"]] == ["R2"]


def test_a_single_room_is_searched_alone(tmp_path: Path, predictor: Predictor):
    path = tmp_path / "one.json"
    save_scene(SceneGraph("one", (bedroom(),), source="test"), path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeliefSceneWarning)  # "0 doors guessed": no connectivity given
        result = plan_search(load_any(path), "towel", predictor=predictor)
    plan = plan_to_dict(result)
    assert [r["id"] for r in plan["rooms"]] == ["r0"] and {w["room"] for w in plan["waypoints"]} == {"r0"}
    assert 0.0 < plan["rooms"][0]["probability"] < 1.0  # P(a towel is in it), not a share of the building
    assert math.isfinite(plan["expected_distance"]) and plan["unreachable"] == []
    _check_plan(plan, load_any(path))


def test_a_scene_without_connectivity_warns_and_guesses_doors(
    tmp_path: Path, predictor: Predictor, capsys: pytest.CaptureFixture[str]
):
    path = tmp_path / "two.json"
    save_scene(SceneGraph("two", (bedroom(), kitchen()), source="test"), path)  # touching at x = 4, no edges
    with pytest.warns(BeliefSceneWarning, match="no connectivity file and no known doors; 1 doors guessed"):
        result = plan_search(load_any(path), "towel", predictor=predictor)
    assert result.connectivity.fallback and result.connectivity.source == "touching-boxes"
    (door,) = result.connectivity.portals
    assert set(door.rooms) == {"r0", "r1"} and door.ends[0] == (4.0, 1.5, 0.0)  # mid-wall
    _check_plan(plan_to_dict(result), load_any(path))
    out = tmp_path / "plan.json"
    with pytest.warns(BeliefSceneWarning, match="doors guessed"):
        code, stdout, _ = _search([str(path), "--target", "towel", "--out", str(out)], capsys)
    assert code == 0 and "connectivity: touching-boxes (guessed: touching boxes)" in stdout
    connectivity = {"source": "touching-boxes", "fallback": True, "rules": [], "guessed_portals": 0}
    assert json.loads(out.read_text())["connectivity"] == connectivity


def test_rooms_no_path_reaches_are_named_and_the_rest_is_planned(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    far = Room("r9", Bounds((50.0, 50.0, 0.0), (53.0, 53.0, 2.5)), "bathroom")
    path = tmp_path / "isolated.json"
    save_scene(SceneGraph("isolated", (bedroom(), kitchen(), far), source="test", edges=(("r0", "r1"),)), path)
    out = tmp_path / "plan.json"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, stdout, err = _search([str(path), "--target", "towel", "--out", str(out)], capsys)
    assert code == 0 and "error" not in err
    messages = [str(w.message) for w in caught if issubclass(w.category, BeliefSceneWarning)]
    plan = json.loads(out.read_text())
    q = {r["id"]: r["probability"] for r in plan["rooms"]}
    held = (1 - (1 - q["r0"]) * (1 - q["r1"])) / (1 - (1 - q["r0"]) * (1 - q["r1"]) * (1 - q["r9"]))
    assert messages == [  # the edge's door is put mid-wall, as for touching boxes; r9 is 46 m from the others
        "scene isolated: no connectivity file and no known doors; 1 doors guessed from touching room boxes "
        "(every shared wall becomes a door)",
        f"scene isolated: no path from r0 reaches 1 of 3 rooms (r9); the reachable part, which holds P = {held:.2f}, "
        "is planned",
    ]
    assert plan["unreachable"] == ["r9"] and plan["rooms"][-1]["id"] == "r9"
    assert plan["unreachable_rooms"] == [{"id": "r9", "probability": q["r9"]}] and q["r9"] > 0.5  # a bathroom
    assert plan["reachable_probability"] == pytest.approx(held, abs=1e-6) and 0.0 < held < 1.0
    assert f"for the reachable part, which holds P = {held:.2f}" in stdout
    assert f"unreachable from r0: 1 rooms (r9 {q['r9']:.2f})" in stdout
    _check_plan(plan, load_any(path), reachable={"r0", "r1"})


def test_the_time_budget_picks_the_exact_order_or_local_search(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    path = tmp_path / "two.json"
    save_scene(SceneGraph("two", (bedroom(), kitchen()), source="test", edges=(("r0", "r1"),)), path)
    out = tmp_path / "plan.json"
    for budget, method in ((None, "exact"), ("0", "local")):
        argv = [str(path), "--target", "towel", "--out", str(out), *(["--time-budget", budget] if budget else [])]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BeliefSceneWarning)
            code, stdout, _ = _search(argv, capsys)
        planner = json.loads(out.read_text())["planner"]
        assert code == 0 and planner["method"] == method and planner["planning_ms"] >= 0
        assert planner["time_budget_ms"] == (50.0 if budget is None else 0.0)
        assert ("exact order" if method == "exact" else "local-search order") in stdout
        assert f"order checked: {json.loads(out.read_text())['order_check']['chosen']} (" in stdout
    code, _, err = _search([str(path), "--target", "towel", "--out", str(out), "--time-budget", "-1"], capsys)
    assert code == 2 and "--time-budget" in err


def test_the_tiny_building_climbs_the_stairs_and_leaves_out_the_far_room(tiny: SceneGraph, predictor: Predictor):
    stairs = Portal(("r5", "r4"), ((0.5, 3.5, 0.0), (3.5, 3.5, 3.0)), "stairs", 4.0)
    doors = [Portal((a, b), ((x, y, 0.0), (x, y, 0.0)), "door") for a, b, x, y in
             [("r1", "r2", 4, 1), ("r2", "r3", 8, 3), ("r1", "r5", 0.5, 3)]]  # fmt: skip
    connectivity = Connectivity((*doors, stairs), "test", False)
    with pytest.warns(BeliefSceneWarning, match=r"reaches 1 of 6 rooms \(r6\)"):
        result = plan_search(tiny, "towel", start=(1.0, 1.0, 0.0), connectivity=connectivity, predictor=predictor)
    assert result.start_room == "r1" and set(result.plan.room_order) == {"r1", "r2", "r3", "r4", "r5"}
    up = next(w for w in result.plan.waypoints if w.room == "r4")
    assert up.position[2] == 3.0 and up.distance >= 4.0  # the flight of stairs is walked
    floors = {0: 0.0, 1: 3.0}
    pieces = _route(tiny, TravelModel(tiny, connectivity), result)
    for level, points, _ in pieces:  # each polyline is drawn on the panel of the floor it lies on
        assert all(abs(p[2] - floors[level]) < 1e-9 for p in points), (level, points)
    leg = next(i for i, w in enumerate(result.plan.waypoints) if w.room == "r4")
    assert {level for level, _, i in pieces if i == leg} == {0, 1}  # the leg up is cut at the stairs


# --- bad input: one line, exit 2 -------------------------------------------------------------------------------


def _procedural_house(tmp_path: Path) -> Path:
    """Two rooms joined by a known edge (no guessing, so no warning line)."""
    path = tmp_path / "house.json"
    scene = house()
    save_scene(SceneGraph(scene.id, scene.rooms, source="procedural", edges=scene.edges), path)
    return path


def _one_error(err: str) -> str:
    """The error line of ``err`` (only ``warning:`` lines beside it, no traceback)."""
    lines = err.strip().splitlines()
    errors = [line for line in lines if line.startswith("error: ")]
    assert len(errors) == 1 and all(line.startswith(("error: ", "warning: ")) for line in lines), err
    assert "Traceback" not in err
    return errors[0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--target", "12345"], "unknown target '12345': not a word"),
        (["--target", "door"], "target 'door' is a door: structure, not an object to search for"),
        (["--target", "window"], "target 'window' is a window"),
        (["--target", "bed", "--start", "999,999,0"], "start [999.0, 999.0, 0.0] is outside every room of h0"),
        (["--target", "bed", "--start", "-1,1,0"], "start [-1.0, 1.0, 0.0] is outside every room"),  # not an option
        (["--target", "bed", "--start", "r99"], "start room 'r99' is not in the scene (rooms: r0, r1, ...)"),
        (["--target", "bed", "--start", "1,2,nan"], "argument --start: '1,2,nan' is not a finite point"),
        (["--target", "bed", "--sensing-radius", "0"], "argument --sensing-radius: must be above 0"),
    ],
)
def test_bad_targets_and_starts_are_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
):
    out = tmp_path / "plan.json"
    code, _, err = _search([str(_procedural_house(tmp_path)), *argv, "--out", str(out)], capsys)
    assert code == 2 and message in _one_error(err) and not out.exists()


def test_a_broken_connectivity_yaml_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    broken = tmp_path / "building.yaml"
    broken.write_text("floors: [1, 2\n", encoding="utf-8")
    out = tmp_path / "plan.json"
    argv = [str(_procedural_house(tmp_path)), "--target", "towel", "--connectivity", str(broken), "--out", str(out)]
    code, _, err = _search(argv, capsys)
    assert code == 2 and f"{broken} (line 2): not valid YAML" in _one_error(err) and not out.exists()


def test_a_connectivity_file_of_another_building_is_one_error_line(
    gibson_data: Path, mp3d_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    house_file, out = mp3d_data / "17DRP5sb8fy.house", tmp_path / "plan.json"
    graph = json.loads((mp3d_data / "17DRP5sb8fy_connectivity.json").read_text())
    graph[3]["image_id"] = "renamed"
    renamed = tmp_path / "renamed_connectivity.json"
    renamed.write_text(json.dumps(graph), encoding="utf-8")
    cases = [
        (gibson_data / "Allensville" / "building.yaml", "does not match scene 17DRP5sb8fy: room r1 lies"),
        (renamed, "does not match 17DRP5sb8fy.house: 1 of its 48 viewpoints are no panorama of the house "
                  "(first: renamed)"),
    ]  # fmt: skip
    for connectivity, message in cases:
        argv = [str(house_file), "--target", "vase", "--connectivity", str(connectivity), "--out", str(out)]
        with pytest.warns(BeliefSceneWarning, match="no category"):
            code, _, err = _search(argv, capsys)
        assert code == 2 and message in _one_error(err) and not out.exists()


def test_api_errors_are_belief_scene_errors(predictor: Predictor):
    scene = SceneGraph("h0", house().rooms, source="procedural", edges=house().edges)
    with pytest.raises(BeliefSceneError, match="unknown target '  ': not a word"):
        plan_search(scene, "  ", predictor=predictor)
    with pytest.raises(BeliefSceneError, match=r"sensing radius must be a positive number of metres, not -1\.0"):
        plan_search(scene, "bed", sensing_radius=-1.0, predictor=predictor)
    with pytest.raises(BeliefSceneError, match=r"start \[1.0, 1.0, inf\] is not a finite point"):
        plan_search(scene, "bed", start=(1.0, 1.0, math.inf), predictor=predictor)
    with warnings.catch_warnings(), pytest.raises(BeliefSceneError, match="the building has no rooms to search"):
        warnings.simplefilter("ignore", BeliefSceneWarning)  # "0 doors guessed"
        plan_search(SceneGraph("empty", ()), "bed", predictor=predictor)


# --- the figure ------------------------------------------------------------------------------------------------


def test_the_figure_is_a_png(mp3d_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    house_file = mp3d_data / "17DRP5sb8fy.house"
    out, figure = tmp_path / "plan.json", tmp_path / "plan.png"
    start = ["--start", "-3.6,1.5,0.1"]  # x below 0: a value, not an option
    argv = [str(house_file), "--target", "vase", *start, "--out", str(out), "--figure", str(figure)]
    with pytest.warns(BeliefSceneWarning, match="no category"):
        code, stdout, _ = _search(argv, capsys)
    assert code == 0 and f"figure -> {figure}" in stdout
    assert figure.read_bytes()[:8] == PNG and figure.stat().st_size > 10_000
    assert json.loads(out.read_text())["start_room"] == "r7"  # the living room holds the point


def test_the_figure_of_an_observed_target(tmp_path: Path):
    scene = SceneGraph("h0", house().rooms, source="procedural", edges=house().edges)
    result = plan_search(scene, "refrigerator", start="r0")
    assert result.observed and result.plan.waypoints[0].room == "r1"
    path = plot_plan(scene, result, tmp_path / "observed.png")
    assert path.read_bytes()[:8] == PNG and path.stat().st_size > 5_000


def test_the_figure_hatches_the_rooms_no_path_reaches(predictor: Predictor):
    from beliefscene.figures.plan import plan_figure

    far = Room("r9", Bounds((50.0, 50.0, 0.0), (53.0, 53.0, 2.5)), "bathroom")
    scene = SceneGraph("isolated", (*house().rooms, far), source="test")
    door = Portal(("r0", "r1"), ((4.0, 1.5, 0.0), (4.0, 1.5, 0.0)), "door")
    with pytest.warns(BeliefSceneWarning, match="reaches 1 of 3 rooms"):
        result = plan_search(scene, "towel", "r0", predictor=predictor, connectivity=Connectivity((door,), "t", False))
    fig = plan_figure(scene, result)
    hatched = [p for ax in fig.axes for p in ax.patches if p.get_hatch()]
    assert len(hatched) == 1 and hatched[0].get_xy() == (50.0, 50.0)  # type: ignore[attr-defined]  # r9, and only r9
    assert f"for the reachable part (P = {result.reachable_probability:.2f})" in fig.texts[-1].get_text()
    assert "unreachable" in [t.get_text() for legend in fig.legends for t in legend.get_texts()]


@pytest.mark.parametrize("target", ["submarine", "xqzzv", "wall"])
def test_a_target_nothing_reads_gets_the_uninformed_sweep_and_a_warning(
    target: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    from beliefscene.ontology.vocabulary import OpenVocabulary

    if target != "wall" and not OpenVocabulary().available:
        pytest.skip("the embedding extra is not installed: such targets are an unknown-target error")
    rooms = (bedroom("r0", 0.0), kitchen("r1", 4.0), bedroom("r2", 7.0))
    path = tmp_path / "row.json"
    save_scene(SceneGraph("row", rooms, source="test", edges=(("r0", "r1"), ("r1", "r2"))), path)
    out = tmp_path / "plan.json"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, stdout, err = _search([str(path), "--target", target, "--start", "r2", "--out", str(out)], capsys)
    assert code == 0 and "error" not in err
    messages = [str(w.message) for w in caught if issubclass(w.category, BeliefSceneWarning)]
    why = (
        "a part of the building, not an object (the label table ignores it)"
        if target == "wall"
        else "no class, annotated object type or meaning matches it"
    )
    assert [m for m in messages if m.startswith(f"target {target!r}")] == [
        f"target {target!r}: {why}; no room is likelier than another, so the plan is the uninformed nearest-room sweep"
    ]
    plan = json.loads(out.read_text())
    assert (plan["class"], plan["informed"], plan["order"]) == ("other", False, "nearest-sweep")
    assert {r["probability"] for r in plan["rooms"]} == {round(1 / 3, 6)}  # no room likelier than another
    assert [r["id"] for r in plan["rooms"]] == ["r2", "r1", "r0"]  # nearest first, not the other bedroom first
    assert "most likely rooms" not in stdout and "uninformed sweep, nearest room first" in stdout
