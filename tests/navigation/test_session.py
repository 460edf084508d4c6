"""The search in the robot's loop (``navigation.session``, ``search --searched/--walked``) and the plan a robot
can follow (``plan.json``'s room types and names, the portals of each walk, the sweep, the target's reading)."""

from __future__ import annotations

import dataclasses
import itertools
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.scene import Bounds, Room, SceneGraph
from beliefscene.io.scene_json import save_scene
from beliefscene.learning.inference import Predictor, load_run
from beliefscene.navigation.portals import Connectivity, Portal
from beliefscene.navigation.search import missed, plan_search, plan_to_dict
from beliefscene.navigation.session import SearchSession
from beliefscene.procedural import building_seed, generate_building
from scenes import house


@pytest.fixture(scope="module")
def predictor() -> Predictor:
    return load_run(None)


@pytest.fixture(scope="module")
def building() -> SceneGraph:
    """A procedural home (15 rooms, 3 of them bath- or toilet rooms) with every towel taken away."""
    scene = generate_building(building_seed(2026, 3))
    rooms = [dataclasses.replace(r, objects=tuple(o for o in r.objects if o.class_name != "towel"))
             for r in scene.rooms]  # fmt: skip
    return dataclasses.replace(scene, rooms=tuple(rooms))


def _top(result_rooms: dict[str, float]) -> str:
    return max(result_rooms, key=lambda r: result_rooms[r])


def test_missed_is_bayes_rule_for_a_miss():
    q, seen = np.array([0.5, 0.5, 0.2, 0.0]), np.array([1.0, 0.9, 0.0, 0.9])
    assert missed(q, seen) == pytest.approx([0.0, 0.05 / 0.55, 0.2, 0.0])


def test_a_searched_room_drops_and_is_visited_later(building: SceneGraph, predictor: Predictor):
    before = plan_search(building, "towel", "r0", predictor=predictor)
    top = _top(before.room_probabilities)
    after = plan_search(building, "towel", "r0", predictor=predictor, searched=[top])
    q, d = before.room_probabilities[top], 0.9
    assert after.room_probabilities[top] == pytest.approx(q * (1 - d) / (1 - q * d))
    assert after.plan.room_order.index(top) > before.plan.room_order.index(top)
    certain = plan_search(building, "towel", "r0", predictor=predictor, searched=[top], detection=1.0)
    assert certain.room_probabilities[top] == 0.0 and certain.plan.room_order[-1] == top  # swept last
    assert plan_to_dict(after)["coverage"] == {"searched": [top], "walked_positions": 0, "detection_probability": d}


def test_a_walked_path_past_a_room_lowers_it(building: SceneGraph, predictor: Predictor):
    before = plan_search(building, "towel", "r0", predictor=predictor)
    top = _top(before.room_probabilities)
    box = building.room(top).bounds
    y = (box.min[1] + box.max[1]) / 2
    walked = [(box.min[0] + 0.2, y, box.min[2]), (box.max[0] - 0.2, y, box.min[2])]  # across its middle
    after = plan_search(building, "towel", "r0", predictor=predictor, walked=walked)
    assert after.room_probabilities[top] < before.room_probabilities[top]
    others = [r for r in before.room_probabilities if r != top]
    assert all(after.room_probabilities[r] == before.room_probabilities[r] for r in others)  # walls block the view


def test_the_session_replans_from_where_the_robot_is(building: SceneGraph, predictor: Predictor):
    session = SearchSession(building, "towel", "r0", predictor=predictor)
    first = session.plan()
    top = first["rooms"][0]["id"]
    box = building.room(top).bounds
    here = ((box.min[0] + box.max[0]) / 2, (box.min[1] + box.max[1]) / 2, box.min[2])
    session.observe(position=here, walked=[tuple(first["start"]), here], searched_rooms=[top])
    second = session.plan()
    assert second["start"] == pytest.approx(list(here), abs=1e-4) and second["start_room"] == top
    assert second["rooms"][0]["id"] != top and second["coverage"]["searched"] == [top]
    session.observe(graph=building)  # a newer graph: the covered rooms stay covered
    assert session.plan()["rooms"][0]["id"] == second["rooms"][0]["id"]
    session.observe(graph=generate_building(building_seed(2026, 3)))  # it sees the towels: the walk to one
    seen = session.plan()
    assert seen["observed"] is True and seen["waypoints"][0]["found_probability"] == 1.0
    with pytest.raises(BeliefSceneError, match="not in the scene"):
        plan_search(building, "towel", "r0", predictor=predictor, searched=["nowhere"])


def test_plan_json_names_rooms_and_the_portals_of_each_walk(building: SceneGraph, predictor: Predictor):
    plan = plan_to_dict(plan_search(building, "towel", "r0", predictor=predictor))
    types = {room.id: room.type for room in building.rooms}
    assert all(r["type"] == types[r["id"]] and r["name"].endswith(r["id"]) for r in plan["rooms"])
    assert plan["sweep_length"] == plan["waypoints"][-1]["distance"]
    assert plan["target_reading"] == {"label": "towel", "class": "towel", "via": "synonym", "similarity": None,
                                      "annotation_type": None}  # fmt: skip
    rooms = [plan["start_room"], *dict.fromkeys(w["room"] for w in plan["waypoints"])]
    legs = plan["legs"]
    assert [(leg["from"], leg["to"]) for leg in legs] == list(itertools.pairwise(rooms))
    for leg in legs:  # a chain of portals from the leg's room to the next
        chain = [leg["from"], *(p["to"] for p in leg["portals"])]
        assert chain[-1] == leg["to"] and [p["from"] for p in leg["portals"]] == chain[:-1]


def test_a_walk_up_the_stairs_says_so(predictor: Predictor):
    low = Room("a", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)), "hallway", 0)
    high = Room("b", Bounds((0.0, 0.0, 3.0), (4.0, 4.0, 5.5)), "bathroom", 1)
    scene = SceneGraph("two-floors", (low, high))
    stairs = Portal(("a", "b"), ((3.5, 1.0, 0.0), (3.5, 3.0, 3.0)), "stairs", 5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = plan_search(
            scene, "towel", "a", predictor=predictor, connectivity=Connectivity((stairs,), "given", False)
        )
    (leg,) = [leg for leg in plan_to_dict(result)["legs"] if leg["to"] == "b"]
    assert leg["portals"] == [
        {"kind": "stairs", "position": [3.5, 2.0, 1.5], "from": "a", "to": "b", "level_change": 1}
    ]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("[[0, 0, 0], [1, 2]]", "(entry 1): a position is three finite numbers"),
        ('{"path": []}', "expected a list of [x, y, z] positions, not a dict"),
        ("[[0, 0, NaN]]", "(entry 0): a position is three finite numbers"),
        ('[[0, "1", 0]]', "(entry 0): a position is three finite numbers"),
        ("[[0, 0", "not valid JSON"),
    ],
)
def test_a_bad_walked_file_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
):
    scene, walked = tmp_path / "house.json", tmp_path / "walked.json"
    save_scene(house(), scene)
    walked.write_text(content)
    code = main(["search", str(scene), "--target", "towel", "--walked", str(walked), "--out", str(tmp_path / "p.json")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith(f"error: {walked}") and message in err
    assert not (tmp_path / "p.json").exists()


def test_search_takes_searched_rooms_and_a_walked_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    scene, walked = tmp_path / "house.json", tmp_path / "walked.json"
    save_scene(house(), scene)
    walked.write_text(json.dumps([[0.5, 0.5, 0.0], [3.5, 0.5, 0.0]]))
    out = tmp_path / "plan.json"
    argv = ["search", str(scene), "--target", "towel", "--out", str(out), "--searched", "r1", "--walked", str(walked)]
    assert main(argv) == 0
    assert "covered without seeing it: rooms r1 searched, 2 walked positions" in capsys.readouterr().out
    plan = json.loads(out.read_text())
    assert plan["coverage"]["searched"] == ["r1"] and plan["coverage"]["walked_positions"] == 2
    assert main([*argv[:-4], "--searched", "r9"]) == 2
    assert "searched room 'r9' is not in the scene" in capsys.readouterr().err
