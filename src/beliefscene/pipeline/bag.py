"""``beliefscene bag IN --out OUT``: complete the scene graphs of a recorded Hydra-ROS run (a ROS 2 bag).

Reads every ``hydra_msgs/msg/DsgUpdate`` of the input bag in time order (``io.ros_bag``), rebuilds each graph
version (a full update is decoded on its own as ``live`` decodes a message; a partial one is applied to the
previous version with spark_dsg's ``update_from_binary`` and its deleted nodes removed), completes the chosen
versions (every one, every N-th, or at most one per ``period`` seconds of bag time) with the model loaded
once, and writes a new rosbag2 with, per completed version and at the input message's bag time, header stamp
and frame id:

- ``/beliefscene/dsg``: the completed graph as a full ``DsgUpdate`` (same sequence number);
- ``/beliefscene/markers``: ``visualization_msgs/msg/MarkerArray`` (``figures.markers``; a DELETEALL first, so
  RViz and Foxglove drop the previous version's markers);
- ``/beliefscene/plan``: with ``--target``, the ``beliefscene.plan/1`` JSON as ``std_msgs/msg/String``, planned
  from the robot's newest pose in the graph (its agent layer), else from the first room.

See ``docs/ros2.md``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from beliefscene.core.errors import BeliefSceneError, escape
from beliefscene.figures.markers import Marker, scene_markers, yaw_quaternion
from beliefscene.io.dsg import decode_error
from beliefscene.io.dsg_guard import bounded_memory, check_json_depth
from beliefscene.io.ros_bag import (
    DSG_UPDATE,
    MARKER_ARRAY,
    STRING,
    BagWriter,
    GraphMessage,
    dsg_update,
    header,
    read_graph_messages,
    string_message,
    typestore,
    where,
)
from beliefscene.pipeline.complete import complete_dsg
from beliefscene.pipeline.live import decode_message
from beliefscene.pipeline.live_search import robot_pose

DSG_TOPIC = "/beliefscene/dsg"
MARKERS_TOPIC = "/beliefscene/markers"
PLAN_TOPIC = "/beliefscene/plan"
MARKER_TYPES = {"cube": 1, "line_strip": 4, "cube_list": 6, "text": 9}
"""``Marker.kind`` -> ``visualization_msgs/msg/Marker`` type (CUBE, LINE_STRIP, CUBE_LIST, TEXT_VIEW_FACING)."""
DELETE_ALL = 3
BAG_FILES = ("metadata.yaml",)
"""What an earlier output bag folder holds besides its ``*.mcap`` / ``*.db3`` files (it may be replaced)."""


@dataclass
class BagRun:
    """What a run did: graph versions read, completed and skipped, messages written per topic, warnings
    (each distinct one printed once)."""

    versions: int = 0
    completed: int = 0
    skipped: int = 0
    written: dict[str, int] = field(default_factory=dict)
    seen: set[str] = field(default_factory=set)
    echo: bool = True

    def warn(self, message: str) -> None:
        if message in self.seen:
            return
        self.seen.add(message)
        if self.echo:
            from tqdm import tqdm

            tqdm.write(f"warning: {escape(message)}", file=sys.stderr)


Version = tuple[GraphMessage, Any]
"""A message and the spark_dsg graph version it makes."""


def graph_versions(messages: Iterator[GraphMessage], source: str, warn: Callable[[str], None]) -> Iterator[Version]:
    """Each message with the graph version it makes: a full update decoded on its own, a partial one applied
    to a copy of the previous version; a message that does not decode (or a partial one with no version
    before it) is one warning naming topic and time, and is skipped."""
    previous: Any = None
    for message in messages:
        at = f"{source}: {where(message.topic, message.time_ns)}"
        if message.full_update or previous is None:
            if not message.full_update:
                warn(f"{at}: a partial update before any full graph; skipped")
                continue
            try:
                graph = decode_message(message.contents, at)
            except BeliefSceneError as error:
                warn(str(error))
                continue
        else:
            try:
                graph = _apply_update(previous, message)
            except Exception as error:  # the C++ decoder raises ValueError, IndexError, RuntimeError, ...
                reason = str(error) if isinstance(error, BeliefSceneError) else decode_error(error)
                warn(f"{at}: the partial update does not apply ({reason}); skipped")
                continue
        previous = graph
        yield message, graph


def _apply_update(previous: Any, message: GraphMessage) -> Any:
    import spark_dsg

    graph = previous.clone()
    check_json_depth(message.contents)
    with bounded_memory(len(message.contents)):
        graph.update_from_binary(message.contents)
    for node in message.deleted_nodes:
        graph.remove_node(spark_dsg.NodeSymbol(node))
    return graph


def chosen(versions: Iterator[Version], every: int | None, period_s: float | None) -> Iterator[Version]:
    """Every ``every``-th version (the first, the ``every + 1``-th, ...), or the first version at least
    ``period_s`` seconds of bag time after the last one chosen; all of them when both are None."""
    last: int | None = None
    for index, (message, graph) in enumerate(versions):
        if every is not None and index % every:
            continue
        if period_s is not None and last is not None and message.time_ns - last < period_s * 1e9:
            continue
        last = message.time_ns
        yield message, graph


def ros_marker(marker: Marker, head: Any) -> Any:
    """One ``visualization_msgs/msg/Marker`` (action ADD) of a ``figures.markers.Marker``."""
    types = typestore().types
    point, colour = types["geometry_msgs/msg/Point"], types["std_msgs/msg/ColorRGBA"]
    x, y, z, w = yaw_quaternion(marker.yaw)
    orientation = types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)
    pose = types["geometry_msgs/msg/Pose"](position=point(*marker.position), orientation=orientation)
    return types["visualization_msgs/msg/Marker"](
        header=head, ns=marker.ns, id=marker.id, type=MARKER_TYPES[marker.kind], action=0, pose=pose,
        scale=types["geometry_msgs/msg/Vector3"](*marker.scale), color=colour(*marker.color),
        lifetime=types["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
        points=[point(*p) for p in marker.points], colors=[colour(*c) for c in marker.colors],
        texture_resource="", texture=types["sensor_msgs/msg/CompressedImage"](header=head, format="", data=_no_bytes()),
        uv_coordinates=[], text=marker.text, mesh_resource="",
        mesh_file=types["visualization_msgs/msg/MeshFile"](filename="", data=_no_bytes()),
        mesh_use_embedded_materials=False,
    )  # fmt: skip


def from_ros_marker(message: Any) -> Marker:
    """The ``figures.markers.Marker`` of a ``visualization_msgs/msg/Marker`` written by ``ros_marker`` (to draw
    or check what a bag holds)."""
    kinds = {number: kind for kind, number in MARKER_TYPES.items()}
    q = message.pose.orientation
    p, s = message.pose.position, message.scale
    return Marker(
        message.ns, int(message.id), kinds[int(message.type)], (p.x, p.y, p.z), (s.x, s.y, s.z),
        (message.color.r, message.color.g, message.color.b, message.color.a), 2 * math.atan2(q.z, q.w),
        tuple((v.x, v.y, v.z) for v in message.points), tuple((c.r, c.g, c.b, c.a) for c in message.colors),
        str(message.text),
    )  # fmt: skip


def _no_bytes() -> Any:
    import numpy as np

    return np.zeros(0, np.uint8)


def marker_array(markers: Sequence[Marker], head: Any) -> Any:
    """A ``MarkerArray``: one DELETEALL marker, then every marker."""
    types = typestore().types
    clear = ros_marker(Marker("", 0, "cube"), head)
    clear.action = DELETE_ALL
    return types[MARKER_ARRAY](markers=[clear, *(ros_marker(m, head) for m in markers)])


def _plan(completion: Any, graph: Any, target: str, predictor: Any, run: BagRun) -> dict[str, Any]:
    """The plan from the robot's newest pose (from the first room when the graph has none, or the pose is
    in no room: a warning)."""
    from beliefscene.navigation.search import plan_search, plan_to_dict
    from beliefscene.ontology import default_ontology

    ontology = _ontology(default_ontology)
    pose = robot_pose(graph)
    start = None if pose is None else pose.position
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = plan_search(completion.input, target, start, predictor=predictor, ontology=ontology)
        except BeliefSceneError as error:
            if start is None:
                raise
            run.warn(f"{error}; the plan starts in the first room")
            result = plan_search(completion.input, target, None, predictor=predictor, ontology=ontology)
    for warning in caught:
        run.warn(str(warning.message))
    return plan_to_dict(result)


@lru_cache(maxsize=1)
def _ontology(load: Callable[[], Any]) -> Any:
    """The shipped ontology, read once per process."""
    return load()


def complete_bag(
    source: str | Path,
    out: str | Path,
    predictor: Any,
    target: str | None = None,
    every: int | None = None,
    period_s: float | None = None,
    storage: str = "mcap",
    topics: Sequence[str] = (),
    propose: str = "auto",
    progress: bool = True,
    echo: bool = True,
) -> BagRun:
    """Complete the graph versions of bag ``source`` and write bag ``out`` (see the module docstring);
    ``out`` is written beside itself first and put in place at the end (an earlier output bag there is
    replaced; any other folder that is not empty is refused)."""
    from tqdm import tqdm

    out = check_bag_arguments(source, out, target)
    run = BagRun(echo=echo)
    work = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        with BagWriter(work / out.name, storage) as bag:
            messages = read_graph_messages(source, topics, run.warn)
            versions = graph_versions(messages, str(source), run.warn)
            bar = tqdm(desc="bag", unit="graph", disable=not progress)
            for message, graph in chosen(_counted(versions, run, bar), every, period_s):
                _complete_one(message, graph, bag, predictor, target, propose, str(source), run)
            bar.close()
            run.written = dict(bag.counts)
        if out.exists():
            shutil.rmtree(out)
        os.replace(work / out.name, out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return run


def _counted(versions: Iterator[Version], run: BagRun, bar: Any) -> Iterator[Version]:
    for item in versions:
        run.versions += 1
        bar.update(1)
        yield item


def _complete_one(message: GraphMessage, graph: Any, bag: BagWriter, predictor: Any, target: str | None,
                  propose: str, source: str, run: BagRun) -> None:  # fmt: skip
    at = f"{source}: {where(message.topic, message.time_ns)}"
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            completed, completion = complete_dsg(graph, predictor, propose, source=at)
        for warning in caught:
            run.warn(str(warning.message))
        plan = _plan(completion, graph, target, predictor, run) if target is not None else None
    except BeliefSceneError as error:
        run.skipped += 1
        run.warn(f"{at}: not completed ({error}); skipped")
        return
    head = header(message.stamp, message.frame_id)
    bag.write(DSG_TOPIC, DSG_UPDATE, message.time_ns,
              dsg_update(message.stamp, message.frame_id, completed.to_binary(), message.sequence))  # fmt: skip
    bag.write(MARKERS_TOPIC, MARKER_ARRAY, message.time_ns, marker_array(scene_markers(completion, plan), head))
    if plan is not None:
        bag.write(PLAN_TOPIC, STRING, message.time_ns, string_message(json.dumps(plan)))
    run.completed += 1


def check_bag_arguments(source: str | Path, out: str | Path, target: str | None) -> Path:
    """Fail before any work (and before the model loads): a missing input, an output that may not be
    written (``_check_out``), an unknown target. Returns ``out``."""
    if not Path(source).exists():
        raise BeliefSceneError("not found", source)
    if target is not None:
        from beliefscene.navigation.targets import target_class

        target_class(target)
    return _check_out(Path(out), Path(source))


def _check_out(out: Path, source: Path) -> Path:
    """``out`` may be new, an empty folder or an earlier output bag (only ``metadata.yaml``, ``*.mcap``,
    ``*.db3``); anything else, and the input bag itself, is refused rather than deleted."""
    if out.exists() and source.exists() and out.resolve() == source.resolve():
        raise BeliefSceneError("is the input bag; write the completed bag to another folder", out)
    if out.exists():
        if not out.is_dir():
            raise BeliefSceneError("is a file; expected a bag folder to write", out)
        others = [p.name for p in out.iterdir() if p.name not in BAG_FILES and p.suffix not in (".mcap", ".db3")]
        if others:
            raise BeliefSceneError(f"holds other files ({', '.join(sorted(others)[:3])}); write to a new folder", out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return out
