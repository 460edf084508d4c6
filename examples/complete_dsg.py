"""Build a small scene graph with spark_dsg (as Hydra would), complete it with beliefscene and read
the predicted objects back. Run: ``python examples/complete_dsg.py [--out completed.sparkdsg]``."""

from __future__ import annotations

import argparse

import numpy as np
import spark_dsg

from beliefscene import complete_dsg, load_run, predicted_nodes


def box(dims: tuple[float, float, float], centre: tuple[float, float, float]) -> spark_dsg.BoundingBox:
    return spark_dsg.BoundingBox(np.array(dims, np.float32), np.array(centre, np.float32))


def build_graph() -> spark_dsg.DynamicSceneGraph:
    """A kitchen (4 m x 3 m) with a refrigerator and a counter, and a living room with a sofa."""
    layers, symbol = spark_dsg.DsgLayers, spark_dsg.NodeSymbol
    graph = spark_dsg.DynamicSceneGraph()
    for i, (name, centre) in enumerate([("kitchen", (2.0, 1.5, 1.25)), ("living room", (6.5, 1.5, 1.25))]):
        room = spark_dsg.RoomNodeAttributes()
        room.name = name
        room.position = np.array(centre)
        room.bounding_box = box((4.0 if i == 0 else 5.0, 3.0, 2.5), centre)
        graph.add_node(layers.ROOMS, symbol("R", i), room)
    graph.insert_edge(symbol("R", 0), symbol("R", 1))
    objects = [(0, 1, (0.4, 2.6, 0.9), (0.7, 0.7, 1.8)), (0, 2, (2.2, 2.7, 0.45), (2.4, 0.6, 0.9)),
               (1, 3, (6.5, 2.5, 0.4), (2.0, 0.9, 0.8))]  # fmt: skip
    for j, (room_index, label, centre, dims) in enumerate(objects):
        obj = spark_dsg.ObjectNodeAttributes()
        obj.semantic_label = label
        obj.position = np.array(centre)
        obj.bounding_box = box(dims, centre)
        graph.add_node(layers.OBJECTS, symbol("O", j), obj)
        graph.insert_edge(symbol("R", room_index), symbol("O", j))
    graph.set_labelspace(spark_dsg.Labelspace({1: "fridge", 2: "counter", 3: "couch"}), layers.OBJECTS)
    return graph


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=None, help="also save the completed graph (.sparkdsg or .json)")
    args = parser.parse_args()
    graph = build_graph()
    completed, _ = complete_dsg(graph, load_run(None))  # the shipped model; proposes blind nodes
    print(f"{graph.num_nodes()} nodes in, {completed.num_nodes()} out")
    for node in predicted_nodes(completed):
        x, y, z = node["position"]
        best = node["metadata"]["candidates"][0]
        print(f"{node['id']}: {node['label']} in room {node['room']} at ({x:.2f}, {y:.2f}, {z:.2f}); "
              f"search first cell {best['cell']} (p = {best['probability']:.3f})")  # fmt: skip
    if args.out:
        completed.save(args.out)
        print(f"completed graph -> {args.out}")


if __name__ == "__main__":
    main()
