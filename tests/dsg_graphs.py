"""Hydra-like spark_dsg graphs for the tests of ``dsg_write`` and ``live`` (import only where
spark_dsg is installed): rooms, places, objects linked through places, an agent, a labelspace,
graph, node and edge metadata."""

from __future__ import annotations

import json
import socket
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import spark_dsg

S, L = spark_dsg.NodeSymbol, spark_dsg.DsgLayers


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (for a ZMQ socket to bind)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _f32(*values: float) -> np.ndarray:
    return np.array(values, dtype=np.float32)


def hydra_graph(rooms: int = 2) -> Any:
    """``rooms`` rooms of 4 m x 4 m side by side (``R0``, ``R1``, ...), two places each (``p``), a
    refrigerator and a couch per room attached through a place, an agent node, a labelspace with
    Hydra-style names, and metadata on the graph, one node and one edge."""
    graph = spark_dsg.DynamicSceneGraph()
    for i in range(rooms):
        room = spark_dsg.RoomNodeAttributes()
        room.name = "kitchen" if i % 2 == 0 else "living room"
        room.position = np.array([4.0 * i + 2, 2, 1.25])
        room.bounding_box = spark_dsg.BoundingBox(_f32(4, 4, 2.5), _f32(4 * i + 2, 2, 1.25))
        graph.add_node(L.ROOMS, S("R", i), room)
        if i:
            graph.insert_edge(S("R", i - 1), S("R", i))
        for j, (x, y) in enumerate([(1.0, 1.0), (3.0, 3.0)]):
            place = spark_dsg.PlaceNodeAttributes()
            place.position = np.array([4.0 * i + x, y, 1.0])
            place.distance = 0.4 + j
            graph.add_node(L.PLACES, S("p", 2 * i + j), place)
            graph.insert_edge(S("R", i), S("p", 2 * i + j))
        for j, (label, centre, dims) in enumerate([(1, (0.5, 3.5, 0.9), (0.7, 0.7, 1.8)),
                                                    (2, (2.5, 1.0, 0.4), (2.0, 0.9, 0.8))]):  # fmt: skip
            obj = spark_dsg.ObjectNodeAttributes()
            obj.semantic_label = label
            obj.name = f"object {j}"
            obj.position = np.array([4.0 * i + centre[0], centre[1], centre[2]])
            obj.bounding_box = spark_dsg.BoundingBox(_f32(*dims), _f32(4 * i + centre[0], centre[1], centre[2]))
            graph.add_node(L.OBJECTS, S("O", 2 * i + j), obj)
            graph.insert_edge(S("p", 2 * i + j), S("O", 2 * i + j))
    for k in range(rooms - 1):
        edge = spark_dsg.EdgeAttributes()
        edge.weight, edge.weighted = 0.25, True
        edge.metadata.set({"hydra": "traversable"})
        graph.insert_edge(S("p", 2 * k + 1), S("p", 2 * k + 2), edge)
    agent = spark_dsg.AgentNodeAttributes()
    agent.position = np.array([1.0, 1.0, 0.5])
    graph.add_node(graph.get_layer_key(L.AGENTS).layer, S("a", 0), agent, ord("a"))
    graph.get_node(S("O", 0)).attributes.metadata.set({"track": 7})
    graph.set_labelspace(spark_dsg.Labelspace({1: "fridge", 2: "couch", 3: "dishwasher"}), L.OBJECTS)
    graph.metadata.add({"robot": "spot"})
    return graph


def spark_json(graph: Any) -> dict[str, Any]:
    """The graph as spark_dsg's own JSON writer writes it (every node and edge with every attribute)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "graph.json"
        graph.save(str(path))
        return dict(json.loads(path.read_text()))


def room_boxes(graph: Any) -> dict[int, Any]:
    """ROOMS-layer node value -> its bounding box."""
    return {node.id.value: node.attributes.bounding_box for node in graph.get_layer(L.ROOMS).nodes}
