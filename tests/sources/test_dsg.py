"""Spark-DSG (Hydra) graphs: build a small DynamicSceneGraph with the spark_dsg API, save it, load it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues

spark_dsg = pytest.importorskip("spark_dsg")

from beliefscene.io.dsg import from_dsg, load_dsg  # noqa: E402
from beliefscene.io.registry import load_any  # noqa: E402


def _f32(*values: float) -> np.ndarray:
    return np.array(values, dtype=np.float32)


def _room(name: str, centre: tuple[float, float, float], dims: tuple[float, float, float] | None) -> object:
    attrs = spark_dsg.RoomNodeAttributes()
    attrs.name = name
    attrs.position = np.array(centre, dtype=float)
    if dims is not None:
        attrs.bounding_box = spark_dsg.BoundingBox(_f32(*dims), _f32(*centre))
    return attrs


def _object(label: int, centre: tuple[float, float, float], dims: tuple[float, float, float], yaw: float = 0.0):
    attrs = spark_dsg.ObjectNodeAttributes()
    attrs.semantic_label = label
    attrs.position = np.array(centre, dtype=float)
    attrs.bounding_box = spark_dsg.BoundingBox(_f32(*dims), _f32(*centre), yaw)
    return attrs


def build_graph():
    """Two rooms (kitchen with a box, living room without: its extent comes from its places),
    objects linked directly to a room, through a place, and not at all."""
    S, L = spark_dsg.NodeSymbol, spark_dsg.DsgLayers
    graph = spark_dsg.DynamicSceneGraph()
    graph.add_node(L.ROOMS, S("R", 0), _room("kitchen", (2, 2, 1.25), (4, 4, 2.5)))
    graph.add_node(L.ROOMS, S("R", 1), _room("living room", (6, 2, 1.25), None))
    graph.insert_edge(S("R", 0), S("R", 1))
    for i, (x, y) in enumerate([(4.5, 0.5), (7.5, 3.5)]):
        place = spark_dsg.PlaceNodeAttributes()
        place.position = np.array([x, y, 1.0])
        graph.add_node(L.PLACES, S("p", i), place)
        graph.insert_edge(S("R", 1), S("p", i))
    graph.add_node(L.OBJECTS, S("O", 0), _object(1, (1, 3, 0.9), (0.8, 0.7, 1.8), yaw=math.pi / 2))
    graph.insert_edge(S("R", 0), S("O", 0))
    graph.add_node(L.OBJECTS, S("O", 1), _object(2, (5, 1, 0.4), (2.0, 0.9, 0.8)))
    graph.insert_edge(S("p", 0), S("O", 1))
    graph.add_node(L.OBJECTS, S("O", 2), _object(3, (3, 1, 0.2), (0.3, 0.3, 0.4)))  # no parent
    graph.add_node(L.OBJECTS, S("O", 3), _object(4, (20, 20, 0.2), (0.3, 0.3, 0.4)))  # no parent, far away
    graph.set_labelspace(spark_dsg.Labelspace({1: "fridge", 2: "couch", 3: "potted plant", 4: "chair"}), L.OBJECTS)
    return graph


@pytest.mark.parametrize("suffix", [".json", ".sparkdsg"])
def test_saved_dsg_loads_as_scene_graph(tmp_path: Path, suffix: str):
    path = tmp_path / f"hydra{suffix}"
    build_graph().save(str(path))
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match=r"\(object O3\): object has no room ancestor"):
        scene = load_any(path, issues)  # .json is told apart from scene JSON by its header
    assert scene.source == "dsg" and scene.id == "hydra"
    kitchen, living = scene.rooms
    assert (kitchen.id, kitchen.type, living.id, living.type) == ("R0", "kitchen", "R1", "living_room")
    assert kitchen.bounds.min == pytest.approx((0, 0, 0)) and kitchen.bounds.max == pytest.approx((4, 4, 2.5))
    # no box: around its places (4.5, 0.5, 1), (7.5, 3.5, 1) and the couch box (4..6, 0.55..1.45, 0..0.8), + 0.25 m
    assert living.bounds.min == pytest.approx((3.75, 0.25, -0.25)) and living.bounds.max == pytest.approx(
        (7.75, 3.75, 1.25)
    )
    assert scene.edges == (("R0", "R1"),)
    fridge, plant = kitchen.objects
    assert (fridge.id, fridge.label, fridge.raw_label) == ("O0", "refrigerator", "fridge")
    assert fridge.yaw == 0.0 and fridge.size == pytest.approx((0.7, 0.8, 1.8))  # quarter turn -> sides swapped
    assert (plant.id, plant.label) == ("O2", "plant")  # no parent: placed by its position
    assert [(o.id, o.label) for o in living.objects] == [("O1", "sofa")]  # through its place
    assert issues.counts == {"object without room": 1}


def test_from_dsg_in_memory():
    with pytest.warns(BeliefSceneWarning):
        scene = from_dsg(build_graph(), name="mem")
    assert scene.id == "mem" and scene.num_objects == 3


def test_broken_dsg_file(tmp_path: Path):
    path = tmp_path / "broken.sparkdsg"
    path.write_bytes(b"not a graph")
    with pytest.raises(BeliefSceneError, match=r"broken\.sparkdsg: not a Spark-DSG binary graph: the file holds text"):
        load_dsg(path)
    path.write_bytes(bytes(range(256)) * 4)  # binary, no header: left to the decoder, which refuses it
    with pytest.raises(BeliefSceneError, match=r"broken\.sparkdsg: not a readable Spark-DSG scene graph"):
        load_dsg(path)
