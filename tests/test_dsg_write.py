"""Belief Scene Graphs written as spark_dsg graphs: ``predict --out X.sparkdsg``, ``convert`` to
spark_dsg, and the API's ``complete_dsg``. Every check reads the output with spark_dsg's own loader."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

spark_dsg = pytest.importorskip("spark_dsg")

from beliefscene.cli.main import main  # noqa: E402
from beliefscene.core.classes import CLASS_SIZE_M  # noqa: E402
from beliefscene.core.labels import CLASSES, map_label  # noqa: E402
from beliefscene.core.scene import BlindNode, Bounds, Candidate, Room, SceneGraph  # noqa: E402
from beliefscene.io.dsg import from_dsg  # noqa: E402
from beliefscene.io.dsg_writer import (  # noqa: E402
    METADATA_KEY,
    PREDICTED_SYMBOL,
    add_predictions,
    label_ids,
    predicted_nodes,
    scene_to_dsg,
)
from beliefscene.pipeline.complete import complete_dsg  # noqa: E402
from dsg_graphs import L, S, hydra_graph, room_boxes, spark_json  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "field_test.json"


@pytest.fixture(scope="module")
def predictor() -> Any:
    from beliefscene.learning.inference import load_run

    return load_run(None)


def _originals_unchanged(before: dict[str, Any], after: dict[str, Any]) -> None:
    """Every node and edge of ``before`` is in ``after`` with every attribute equal."""
    nodes = {node["id"]: node for node in after["nodes"]}
    for node in before["nodes"]:
        assert nodes[node["id"]] == node
    edges = {(edge["source"], edge["target"]): edge for edge in after["edges"]}
    for edge in before["edges"]:
        assert edges[(edge["source"], edge["target"])] == edge
    assert after["layer_keys"] == before["layer_keys"] and after["layer_names"] == before["layer_names"]
    for key, value in before["metadata"].items():
        if key != "labelspaces":
            assert after["metadata"][key] == value


def _inside_parent(graph: Any, nodes: list[dict[str, Any]]) -> None:
    boxes = room_boxes(graph)
    for node in nodes:
        parent = graph.get_node(S(node["id"][0], int(node["id"][1:]))).get_parent()
        assert parent is not None and graph.get_node(parent).layer == graph.get_layer(L.ROOMS).key
        assert boxes[parent].contains(np.asarray(node["position"], dtype=np.float64))


@pytest.mark.parametrize("suffix", [".sparkdsg", ".json"])
def test_predict_writes_the_input_graph_plus_predicted_objects(tmp_path: Path, suffix: str) -> None:
    source = tmp_path / f"hydra{suffix}"
    hydra_graph(3).save(str(source))
    out = tmp_path / "out" / f"completed{suffix}"
    assert main(["predict", str(source), "--out", str(out)]) == 0
    before = spark_dsg.DynamicSceneGraph.load(str(source))
    after = spark_dsg.DynamicSceneGraph.load(str(out))  # spark_dsg's own loader
    _originals_unchanged(spark_json(before), spark_json(after))
    nodes = predicted_nodes(after)
    assert nodes and after.num_nodes() == before.num_nodes() + len(nodes)
    assert all(n["id"].startswith(PREDICTED_SYMBOL) for n in nodes)
    _inside_parent(after, nodes)
    names = after.get_labelspace(L.OBJECTS).labels_to_names
    for node in nodes:
        attrs = after.get_node(S(node["id"][0], int(node["id"][1:]))).attributes
        assert attrs.is_predicted and attrs.name == node["label"] and node["label"] in CLASSES
        assert names[attrs.semantic_label] in (node["label"], "fridge", "couch")  # existing synonyms reused
        assert attrs.bounding_box.is_valid()
        assert node["size"] == pytest.approx(CLASS_SIZE_M[node["label"]], abs=1e-6)
        meta = node["metadata"]
        assert meta["class"] == node["label"] and meta["room"] == node["room"] and meta["grid"] == 16
        assert np.asarray(meta["search"]).shape == (16, 16) and np.asarray(meta["occupancy"]).shape == (16, 16)
        assert sum(map(sum, meta["search"])) == pytest.approx(1.0, abs=1e-3)
        assert len(meta["candidates"]) == 8 and all(0 <= v < 16 for c in meta["candidates"] for v in c["cell"])
    assert set(names.items()) >= {(1, "fridge"), (2, "couch"), (3, "dishwasher")}  # the input's labels stay
    summary = after.metadata.get()[METADATA_KEY]
    assert summary["predicted"] == [n["id"] for n in nodes] and summary["classes"] == list(CLASSES)
    assert (out.parent / "completed.heatmaps.npz").is_file()
    # the predicted nodes are beliefs, not observations: reading the output gives the input's scene
    assert from_dsg(after, "x") == from_dsg(before, "x")


def test_predicting_a_completed_graph_replaces_the_earlier_predictions(tmp_path: Path) -> None:
    source = tmp_path / "hydra.sparkdsg"
    hydra_graph(2).save(str(source))
    first, second = tmp_path / "first.sparkdsg", tmp_path / "second.sparkdsg"
    assert main(["predict", str(source), "--out", str(first)]) == 0
    assert main(["predict", str(first), "--out", str(second)]) == 0
    one = spark_dsg.DynamicSceneGraph.load(str(first))
    two = spark_dsg.DynamicSceneGraph.load(str(second))
    assert [n["id"] for n in predicted_nodes(two)] == [n["id"] for n in predicted_nodes(one)]
    assert two.num_nodes() == one.num_nodes()


def test_predicted_ids_skip_ids_taken_by_the_input() -> None:
    graph = hydra_graph(1)
    taken = spark_dsg.ObjectNodeAttributes()
    taken.name = "someone else's Z0"
    graph.add_node(L.OBJECTS, S(PREDICTED_SYMBOL, 0), taken)
    room = Room("R0", Bounds((0, 0, 0), (4, 4, 2.5)),
                blind=(BlindNode("lamp", position=(1.0, 1.0, 0.8), cell=(4, 4),
                                 candidates=(Candidate((1.0, 1.0, 0.8), (4, 4), 0.2),)),))  # fmt: skip
    symbols = add_predictions(graph, SceneGraph("b", (room,)))
    assert [str(s) for s in symbols] == [f"{PREDICTED_SYMBOL}(1)"]
    assert graph.get_node(S(PREDICTED_SYMBOL, 0)).attributes.name == "someone else's Z0"
    lamp = predicted_nodes(graph)[0]
    assert lamp["room"] == "R0" and lamp["metadata"]["candidates"][0]["cell"] == [4, 4]
    assert "search" not in lamp["metadata"]  # no maps given


def test_label_ids_reuse_synonyms_and_add_missing_classes() -> None:
    graph = hydra_graph(1)
    ids = label_ids(graph, ["refrigerator", "sofa", "lamp", "plant"])
    assert ids["refrigerator"] == 1 and ids["sofa"] == 2  # "fridge", "couch"
    assert {ids["lamp"], ids["plant"]} == {4, 5}
    names = graph.get_labelspace(L.OBJECTS).labels_to_names
    assert names[ids["lamp"]] == "lamp" and names[3] == "dishwasher"


def test_convert_scene_json_to_spark_dsg_and_back(tmp_path: Path) -> None:
    out = tmp_path / "field.sparkdsg"
    assert main(["convert", str(EXAMPLE), "--out", str(out)]) == 0
    graph = spark_dsg.DynamicSceneGraph.load(str(out))
    back = tmp_path / "back.json"
    assert main(["convert", str(out), "--out", str(back)]) == 0
    original, again = json.loads(EXAMPLE.read_text()), json.loads(back.read_text())
    assert len(again["rooms"]) == len(original["rooms"])
    for a, b in zip(original["rooms"], again["rooms"], strict=True):
        assert b["type"] == a["type"]
        assert b["bounds"]["min"] == pytest.approx(a["bounds"]["min"], abs=1e-4)
        assert [o["label"] for o in b["objects"]] == [map_label(o["label"]) or o["label"] for o in a["objects"]]
        np.testing.assert_allclose([o["position"] for o in b["objects"]], [o["position"] for o in a["objects"]],
                                   atol=1e-4)  # fmt: skip
    rooms = list(graph.get_layer(L.ROOMS).nodes)
    assert [r.attributes.metadata.get()[METADATA_KEY]["id"] for r in rooms] == [r["id"] for r in original["rooms"]]
    assert predicted_nodes(graph) == []  # the example's blind nodes are not placed yet
    unplaced = graph.metadata.get()[METADATA_KEY]["unplaced"]
    assert sum(len(v) for v in unplaced.values()) == sum(len(r.get("blind", [])) for r in original["rooms"])


def test_completed_scene_json_converts_with_predicted_nodes(tmp_path: Path) -> None:
    completed = tmp_path / "completed.json"
    assert main(["predict", str(EXAMPLE), "--out", str(completed)]) == 0
    out = tmp_path / "completed.sparkdsg"
    assert main(["convert", str(completed), "--out", str(out)]) == 0
    graph = spark_dsg.DynamicSceneGraph.load(str(out))
    nodes = predicted_nodes(graph)
    assert len(nodes) == 4
    _inside_parent(graph, nodes)


def test_complete_dsg_in_memory_leaves_the_input_alone(predictor: Any) -> None:
    graph = hydra_graph(2)
    before = spark_json(graph)
    completed, completion = complete_dsg(graph, predictor)
    assert spark_json(graph) == before
    nodes = predicted_nodes(completed)
    assert len(nodes) == sum(len(r.blind) for r in completion.completed.rooms) > 0
    _inside_parent(completed, nodes)


def test_the_completed_graph_carries_every_rooms_presence_probabilities(predictor: Any, tmp_path: Path) -> None:
    """A robot-side planner reads P(an unseen one of each class is in the room) from the graph's metadata
    and from the heatmap file (issue 19): the same numbers as the completion, for every room."""
    from beliefscene.composition.presence import REPEATS, another_probability
    from beliefscene.io.completion_file import write_dsg_completion

    graph = hydra_graph(2)
    completed, completion = complete_dsg(graph, predictor)
    assert completion.presence is not None and completion.presence.shape == (2, len(CLASSES))
    presence = completed.metadata.get()["beliefscene"]["presence"]
    assert set(presence) == {"R0", "R1"}
    kitchen = presence["R0"]
    # the kitchen shows a refrigerator: "another one" is the repeat rule; a stove is likelier than a bed
    repeat = another_probability(REPEATS.get("refrigerator", 0.0))
    assert kitchen.get("refrigerator", 0.0) == pytest.approx(repeat, abs=1e-3)
    assert kitchen["stove"] > kitchen.get("bed", 0.0) and all(0 < p <= 1 for p in kitchen.values())
    _out, npz = write_dsg_completion(completion, tmp_path / "out.sparkdsg", graph)
    with np.load(npz) as data:
        assert np.allclose(data["presence"], completion.presence)


def test_matterport_house_through_spark_dsg(shared_data: Path, predictor: Any) -> None:
    from beliefscene.io.mp3d import load_house

    house = shared_data / "mp3d" / "17DRP5sb8fy.house"
    if not house.is_file():
        pytest.skip("the Matterport house is not present")
    scene = load_house(house)
    graph, _ = scene_to_dsg(scene)
    again = from_dsg(graph, scene.id)
    assert [r.type for r in again.rooms] == [r.type for r in scene.rooms]
    assert [len(r.objects) for r in again.rooms] == [len(r.objects) for r in scene.rooms]
    completed, _ = complete_dsg(graph, predictor)
    _inside_parent(completed, predicted_nodes(completed))


def test_bad_spark_dsg_input_is_one_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "broken.sparkdsg"
    bad.write_bytes(b"\xdd\x09\x00garbage")
    assert main(["predict", str(bad), "--out", str(tmp_path / "o.sparkdsg")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "broken.sparkdsg" in err and "\n" not in err
    assert not (tmp_path / "o.sparkdsg").exists()


def test_rounded_maps_are_pythons_round_exactly() -> None:
    from beliefscene.io.dsg_writer import rounded

    rng = np.random.default_rng(0)
    ties = np.arange(-200, 200) / 64  # exact binary halves of the 5th decimal (1/64 = 0.015625)
    near = (np.arange(1000) + 0.5) / 1e5
    values = np.concatenate([
        rng.random(5000).astype(np.float32).astype(np.float64), rng.normal(size=1000), ties, near,
        np.nextafter(near, 0), np.nextafter(near, 1), [0.0, -0.0, -1e-7, 1e-7, 3e12, -7e30, np.inf, -np.inf, np.nan],
    ])  # fmt: skip
    for decimals in (4, 5):
        expected = [round(v, decimals) for v in values.tolist()]
        assert json.dumps(rounded(values, decimals).tolist()) == json.dumps(expected)


def test_a_labelspace_set_by_layer_id_as_hydra_does_is_read_and_extended(predictor: Any) -> None:
    """Hydra sets the objects' labelspace with ``set_labelspace(labels, 2)`` (the layer id): the labels are
    read from there, and predicted classes are added there, not to a second labelspace."""
    graph = hydra_graph(2)
    names = dict(graph.get_labelspace(L.OBJECTS).labels_to_names)
    graph.set_labelspace(spark_dsg.Labelspace({}), L.OBJECTS)
    graph.set_labelspace(spark_dsg.Labelspace(names), 2)
    scene = from_dsg(graph, "hydra")
    assert {map_label(o.label) for room in scene.rooms for o in room.objects} == {"refrigerator", "sofa"}
    completed, _ = complete_dsg(graph, predictor)
    assert not completed.get_labelspace(L.OBJECTS).labels_to_names  # nothing written under the name
    by_id = completed.get_labelspace(2).labels_to_names
    assert {n.attributes.name for n in completed.get_layer(L.OBJECTS).nodes if n.attributes.is_predicted} <= set(
        by_id.values()
    )


def test_a_scene_through_spark_dsg_keeps_its_polygons_and_levels_and_gains_a_building_node() -> None:
    """Issue 21: the graph written has Hydra's building node, and room polygons and levels come back."""
    l_room = Room("r0", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)), "living_room", level=1,
                  polygon=((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 4.0), (0.0, 4.0)))  # fmt: skip
    plain = Room("r1", Bounds((4.0, 0.0, 0.0), (7.0, 4.0, 2.5)), "kitchen")
    scene = SceneGraph("flat", (l_room, plain), edges=(("r0", "r1"),))
    graph, rooms = scene_to_dsg(scene)
    building = graph.get_layer(L.BUILDINGS)
    assert building.num_nodes() == 1 and building.get_node(S("B", 0)).attributes.name == "flat"
    assert {graph.get_node(s).get_parent() for s in rooms.values()} == {S("B", 0).value}
    again = from_dsg(spark_dsg.DynamicSceneGraph.from_binary(graph.to_binary()), "flat")
    assert again.rooms[0].polygon == l_room.polygon and again.rooms[0].level == 1
    assert again.rooms[1].polygon is None and again.rooms[1].level == 0


def test_a_hostile_polygon_in_room_metadata_is_ignored() -> None:
    graph, rooms = scene_to_dsg(SceneGraph("s", (Room("r0", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5))),)))
    for bad in ([[0, 0], [1, "x"], [1, 1]], [[0, 0]] * 2, "polygon", [[0, 0, 0], [1, 1, 1], [1, 0, 1]]):
        graph.get_node(rooms["r0"]).attributes.metadata.set({"beliefscene": {"polygon": bad, "level": True}})
        room = from_dsg(graph, "s").rooms[0]
        assert room.polygon is None and room.level == 0
    graph.get_node(rooms["r0"]).attributes.metadata.set({"beliefscene": {"polygon": [[0, 0], [1e9, 0], [1, 1]]}})
    with pytest.warns(UserWarning, match="polygon dropped"):
        assert from_dsg(graph, "s").rooms[0].polygon is None


def test_a_graph_without_any_objects_labelspace_warns_once() -> None:
    graph = hydra_graph(2)
    graph.set_labelspace(spark_dsg.Labelspace({}), L.OBJECTS)
    with pytest.warns(UserWarning, match="no OBJECTS labelspace") as caught:
        from_dsg(graph, "hydra")
    assert sum("no OBJECTS labelspace" in str(w.message) for w in caught) == 1
