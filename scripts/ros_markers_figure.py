"""Draw ``docs/images/ros_markers.png``: what ``beliefscene bag`` puts on ``/beliefscene/markers``, drawn from
the markers read back out of the bag it writes.

    python scripts/ros_markers_figure.py [--seed 3] [--target microwave] [--cut r13] [--out PNG]

A procedural house (``generate_building``) is recorded as a Hydra-ROS run would be: three growing graph
versions (``hydra_msgs/msg/DsgUpdate``, frame ``map``, the robot's pose in the agent layer at the newest
room), with the room-room edges of room ``--cut`` left out (a room the robot has seen but found no way into,
so the plan marks it unreachable); ``complete_bag`` completes them; the last ``MarkerArray`` is read back
with rosbags, each marker turned back into a ``figures.markers.Marker`` and drawn from above. Prints the
markers per namespace.
"""

from __future__ import annotations

import argparse
import datetime
import tempfile
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import spark_dsg
from rosbags.rosbag2 import Reader

from beliefscene.core.scene import SceneGraph
from beliefscene.figures.markers import plot_markers
from beliefscene.io.dsg_writer import scene_to_dsg
from beliefscene.io.ros_bag import DSG_UPDATE, BagWriter, dsg_update, typestore
from beliefscene.learning.inference import load_run
from beliefscene.pipeline.bag import MARKERS_TOPIC, complete_bag, from_ros_marker
from beliefscene.procedural import generate_building

TIMES_NS = (1_700_000_010_000_000_000, 1_700_000_012_000_000_000, 1_700_000_014_000_000_000)


def _grown(scene: SceneGraph, rooms: int) -> SceneGraph:
    kept = {room.id for room in scene.rooms[:rooms]}
    return replace(scene, rooms=scene.rooms[:rooms], edges=tuple(e for e in scene.edges if set(e) <= kept))


def record(scene: SceneGraph, path: Path) -> None:
    """Three growing versions of ``scene`` as a Hydra-ROS bag, the robot in the newest room."""
    counts = (len(scene.rooms) - 2, len(scene.rooms) - 1, len(scene.rooms))
    with BagWriter(path, "mcap") as bag:
        for i, (count, time_ns) in enumerate(zip(counts, TIMES_NS, strict=True)):
            version = _grown(scene, count)
            graph, _ = scene_to_dsg(version)
            (x0, y0, z0), (x1, y1, _) = version.rooms[-1].bounds.min, version.rooms[-1].bounds.max
            agent = spark_dsg.AgentNodeAttributes()
            agent.position = np.array([(x0 + x1) / 2, (y0 + y1) / 2, z0 + 0.5])
            agent.timestamp = datetime.timedelta(microseconds=time_ns // 1000)
            graph.add_node(graph.get_layer_key(spark_dsg.DsgLayers.AGENTS).layer, spark_dsg.NodeSymbol("a", i), agent,
                           ord("a"))  # fmt: skip
            bag.write("/hydra/backend/dsg", DSG_UPDATE, time_ns, dsg_update((time_ns // 10**9, 0), "map",
                                                                            graph.to_binary(), i))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--target", default="microwave")
    parser.add_argument("--cut", default="r13", help="room id whose room-room edges are left out")
    parser.add_argument("--out", default="docs/images/ros_markers.png")
    args = parser.parse_args()
    scene = generate_building(args.seed, "house")
    scene = replace(scene, edges=tuple(e for e in scene.edges if args.cut not in e))
    with tempfile.TemporaryDirectory() as folder:
        record(scene, Path(folder) / "in")
        complete_bag(Path(folder) / "in", Path(folder) / "out", load_run(None), args.target, progress=False)
        with Reader(Path(folder) / "out") as reader:
            connections = [c for c in reader.connections if c.topic == MARKERS_TOPIC]
            arrays = [typestore().deserialize_cdr(data, c.msgtype) for c, _t, data in reader.messages(connections)]
    markers = [from_ros_marker(m) for m in arrays[-1].markers[1:]]  # the first one is DELETEALL
    print(dict(Counter(m.ns for m in markers)))
    title = (f"/beliefscene/markers of {scene.id}, last version ({len(scene.rooms)} rooms), --target {args.target}\n"
             f"rooms, observed objects (grey), blind nodes (class colours, probability), {args.target} heatmap "
             "(viridis), plan (orange), unreachable room (red)")  # fmt: skip
    print(f"figure -> {plot_markers(markers, args.out, title)}")


if __name__ == "__main__":
    main()
