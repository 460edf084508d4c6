"""ROS 2 bags in and out (``beliefscene bag``) and the Foxglove view (``beliefscene view``), ``docs/ros2.md``:
a Hydra-like bag is written with rosbags from real given scenes (the first rooms of a Gibson building, as a
robot's graph grows; the shipped example scene without ../shared), completed, and read back."""

from __future__ import annotations

import base64
import datetime
import json
import os
import socket
import struct
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rosbags")
pytest.importorskip("spark_dsg")
pytest.importorskip("foxglove")

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.scene import SceneGraph
from beliefscene.io.dsg_writer import predicted_nodes, scene_to_dsg
from beliefscene.io.registry import load_any
from beliefscene.io.ros_bag import DSG_UPDATE, STRING, BagWriter, dsg_update, read_graph_messages, string_message
from beliefscene.io.scene_json import save_scene
from beliefscene.pipeline.bag import DSG_TOPIC, MARKERS_TOPIC, PLAN_TOPIC, complete_bag, from_ros_marker
from scenes import house

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
FIELD_TEST = REPO / "src" / "beliefscene" / "resources" / "field_test.json"
GRAPH_TOPIC = "/hydra/backend/dsg"
TIMES_NS = (1_700_000_010_000_000_000, 1_700_000_011_500_000_000, 1_700_000_013_000_000_000)


def _building() -> SceneGraph:
    """A real building when ../shared is there (a Gibson home, 4 rooms kept), else the shipped example."""
    gibson = SHARED_DATA / "gibson3dsg-buildings" / "gibson-b01.json"
    scene = load_any(gibson if gibson.is_file() else FIELD_TEST, Issues())
    return replace(scene, rooms=scene.rooms[:4])


def _grown(scene: SceneGraph, rooms: int) -> SceneGraph:
    """The graph after the robot has seen the first ``rooms`` rooms."""
    kept = {room.id for room in scene.rooms[:rooms]}
    return replace(scene, rooms=scene.rooms[:rooms], edges=tuple(e for e in scene.edges if set(e) <= kept))


def robot_at(scene: SceneGraph) -> tuple[float, float, float]:
    """Where the robot is when it has seen ``scene``: the centre of the newest room, 0.5 m above its floor."""
    (x0, y0, z0), (x1, y1, _) = scene.rooms[-1].bounds.min, scene.rooms[-1].bounds.max
    return ((x0 + x1) / 2, (y0 + y1) / 2, z0 + 0.5)


def _add_robot(graph: Any, position: tuple[float, float, float], time_ns: int) -> None:
    """An agent node (Hydra's robot pose) at ``position``."""
    import numpy as np
    import spark_dsg

    agent = spark_dsg.AgentNodeAttributes()
    agent.position = np.array(position)
    agent.timestamp = datetime.timedelta(microseconds=time_ns // 1000)
    layer = graph.get_layer_key(spark_dsg.DsgLayers.AGENTS).layer
    graph.add_node(layer, spark_dsg.NodeSymbol("a", 0), agent, ord("a"))


def hydra_bag(path: Path, storage: str, extra: Sequence[tuple[str, str, int, Any]] = ()) -> list[SceneGraph]:
    """A bag as Hydra-ROS records one: three growing graph versions as full ``DsgUpdate`` messages on
    ``GRAPH_TOPIC`` (frame ``map``; the robot's pose in the agent layer), a chatter topic beside them, and
    ``extra`` messages."""
    scene = _building()
    versions = [_grown(scene, k) for k in (max(1, len(scene.rooms) - 2), len(scene.rooms) - 1, len(scene.rooms))]
    with BagWriter(path, storage) as bag:
        bag.write("/chatter", STRING, TIMES_NS[0] - 1, string_message("hello"))
        for i, (version, time_ns) in enumerate(zip(versions, TIMES_NS, strict=True)):
            graph, _ = scene_to_dsg(version)
            _add_robot(graph, robot_at(version), time_ns)
            bag.write(GRAPH_TOPIC, DSG_UPDATE, time_ns, dsg_update((time_ns // 10**9, 5), "map", graph.to_binary(), i))
        for topic, msgtype, time_ns, message in extra:
            bag.write(topic, msgtype, time_ns, message)
    return versions


def read_back(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """topic -> [(bag time, decoded message)] of a bag, read with rosbags."""
    from rosbags.rosbag2 import Reader

    from beliefscene.io.ros_bag import typestore

    found: dict[str, list[tuple[int, Any]]] = {}
    with Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, time_ns, data in reader.messages():
            found.setdefault(connection.topic, []).append(
                (time_ns, typestore().deserialize_cdr(data, connection.msgtype))
            )
    found["types"] = [(0, types)]
    return found


@pytest.fixture(scope="module")
def predictor() -> Iterator[Any]:
    """The shipped model, on one torch thread (several threads on a busy machine are 5x slower here)."""
    import torch

    from beliefscene.learning.inference import load_run

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield load_run(None)
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def mcap_run(tmp_path_factory: pytest.TempPathFactory, predictor: Any) -> tuple[Path, dict[str, Any], list[SceneGraph]]:
    folder = tmp_path_factory.mktemp("bag")
    versions = hydra_bag(folder / "in", "mcap")
    complete_bag(folder / "in", folder / "out", predictor, target="lamp", progress=False, echo=False)
    return folder, read_back(folder / "out"), versions


def test_completed_bag_counts_types_times_and_frames(mcap_run: tuple[Path, dict[str, Any], list[SceneGraph]]) -> None:
    _folder, out, _versions = mcap_run
    assert out["types"][0][1] == {DSG_TOPIC: DSG_UPDATE, MARKERS_TOPIC: "visualization_msgs/msg/MarkerArray",
                                  PLAN_TOPIC: STRING}  # fmt: skip
    for topic in (DSG_TOPIC, MARKERS_TOPIC, PLAN_TOPIC):
        assert [t for t, _ in out[topic]] == list(TIMES_NS)
    for i, (time_ns, message) in enumerate(out[DSG_TOPIC]):
        assert (message.header.stamp.sec, message.header.stamp.nanosec, message.header.frame_id) == (
            time_ns // 10**9, 5, "map")  # fmt: skip
        assert message.full_update and message.sequence_number == i
    for _t, array in out[MARKERS_TOPIC]:
        assert array.markers[0].action == 3  # DELETEALL first
        assert {m.header.frame_id for m in array.markers} == {"map"}


def test_markers_match_the_completed_graph(mcap_run: tuple[Path, dict[str, Any], list[SceneGraph]]) -> None:
    import spark_dsg

    _folder, out, versions = mcap_run
    for (_t, update), (_t2, array), (_t3, plan_message), version in zip(
        out[DSG_TOPIC], out[MARKERS_TOPIC], out[PLAN_TOPIC], versions, strict=True
    ):
        graph = spark_dsg.DynamicSceneGraph.from_binary(bytes(update.layer_contents))
        predicted = predicted_nodes(graph)
        assert predicted, "every version places blind nodes"
        markers = [from_ros_marker(m) for m in array.markers[1:]]
        boxes = [m for m in markers if m.ns == "blind"]
        assert sorted(tuple(round(v, 4) for v in m.position) for m in boxes) == sorted(
            tuple(round(v, 4) for v in p["position"]) for p in predicted)  # fmt: skip
        labels = sorted(m.text.split()[0] for m in markers if m.ns == "blind_labels")
        assert labels == sorted(p["label"] for p in predicted)
        rooms = [n for n in graph.get_layer(spark_dsg.DsgLayers.ROOMS).nodes]
        assert len([m for m in markers if m.ns == "rooms"]) == len(rooms)
        plan = json.loads(plan_message.data)
        assert plan["format"] == "beliefscene.plan/1" and plan["class"] == "lamp"
        assert plan["start"] == pytest.approx(robot_at(version), abs=1e-3)  # from the robot's pose
        (line,) = [m for m in markers if m.ns == "plan"]
        expected = [plan["start"]] + [w["position"] for w in plan["waypoints"]]
        assert [c for p in line.points for c in p] == pytest.approx([c for p in expected for c in p], abs=1e-6)
        assert len([m for m in markers if m.ns == "unreachable"]) == len(plan["unreachable"])
        cells = [m for m in markers if m.ns == "heatmap/lamp"]
        assert cells and all(len(m.points) == len(m.colors) > 0 for m in cells)


def test_sqlite_bags_every_second_version_through_the_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          predictor: Any) -> None:  # fmt: skip
    hydra_bag(tmp_path / "in", "sqlite3")
    code = main(["bag", str(tmp_path / "in"), "--out", str(tmp_path / "out"), "--every", "2", "--storage", "sqlite3",
                 "--no-progress"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert list((tmp_path / "out").glob("*.db3"))
    out = read_back(tmp_path / "out")
    assert [t for t, _ in out[DSG_TOPIC]] == [TIMES_NS[0], TIMES_NS[2]]
    assert [t for t, _ in out[MARKERS_TOPIC]] == [TIMES_NS[0], TIMES_NS[2]]
    assert PLAN_TOPIC not in out
    assert "3 graph versions read, 2 completed" in capsys.readouterr().out


def test_bad_messages_are_named_and_the_rest_goes_on(tmp_path: Path) -> None:
    import numpy as np

    garbage = dsg_update((9, 0), "map", b"\x00not a graph", 7)
    later = TIMES_NS[2] + 10**9
    hydra_bag(tmp_path / "in", "mcap", [(GRAPH_TOPIC, DSG_UPDATE, later, garbage)])
    with BagWriter(tmp_path / "cdr", "mcap") as bag:  # a DsgUpdate whose CDR bytes are cut
        bag.write(GRAPH_TOPIC, DSG_UPDATE, TIMES_NS[0], garbage)
        bag._writer.write(bag._connections[GRAPH_TOPIC], TIMES_NS[1], bytes(4))
    warned: list[str] = []
    assert [m.time_ns for m in read_graph_messages(tmp_path / "cdr", warn=warned.append)] == [TIMES_NS[0]]
    assert len(warned) == 1 and f"{GRAPH_TOPIC} at 1700000011.500000000 s" in warned[0] and "DsgUpdate" in warned[0]

    from beliefscene.pipeline.bag import graph_versions

    warned.clear()
    versions = list(graph_versions(read_graph_messages(tmp_path / "in", warn=warned.append), "in", warned.append))
    assert [m.time_ns for m, _g in versions] == list(TIMES_NS)
    assert len(warned) == 1 and f"{GRAPH_TOPIC} at {later // 10**9}.000000000 s" in warned[0]
    assert "not a Spark-DSG graph message" in warned[0]
    assert np.all([g.num_nodes() > 0 for _m, g in versions])


def test_partial_updates_apply_to_the_previous_version(tmp_path: Path) -> None:
    import numpy as np
    import spark_dsg

    from beliefscene.io.ros_bag import header, typestore
    from beliefscene.pipeline.bag import graph_versions

    scene = _building()
    first, _ = scene_to_dsg(_grown(scene, 2))
    second, _ = scene_to_dsg(_grown(scene, 3))
    gone = next(n for n in second.get_layer(spark_dsg.DsgLayers.OBJECTS).nodes)  # deleted by the update
    partial = typestore().types[DSG_UPDATE](
        header=header((11, 0), "map"), layer_contents=np.frombuffer(second.to_binary(), np.uint8),
        deleted_nodes=np.array([gone.id.value], np.uint64), deleted_edges=np.zeros(0, np.uint64),
        full_update=False, sequence_number=1,
    )  # fmt: skip
    with BagWriter(tmp_path / "in", "mcap") as bag:
        bag.write(GRAPH_TOPIC, DSG_UPDATE, TIMES_NS[0], partial)  # no full graph before it: skipped
        bag.write(GRAPH_TOPIC, DSG_UPDATE, TIMES_NS[1], dsg_update((10, 0), "map", first.to_binary(), 0))
        bag.write(GRAPH_TOPIC, DSG_UPDATE, TIMES_NS[2], partial)
    warned: list[str] = []
    versions = list(graph_versions(read_graph_messages(tmp_path / "in"), "in", warned.append))
    assert [m.time_ns for m, _g in versions] == list(TIMES_NS[1:])
    assert len(warned) == 1 and "partial update before any full graph" in warned[0]
    rooms = versions[1][1].get_layer(spark_dsg.DsgLayers.ROOMS).num_nodes()
    assert rooms == second.get_layer(spark_dsg.DsgLayers.ROOMS).num_nodes() == 3
    assert not versions[1][1].has_node(gone.id) and versions[1][1].num_nodes() == second.num_nodes() - 1


def test_a_cut_off_mcap_bag_keeps_what_was_recorded(tmp_path: Path) -> None:
    hydra_bag(tmp_path / "in", "mcap")
    (file,) = (tmp_path / "in").glob("*.mcap")
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2])  # cut in the middle: no summary, no footer, a message cut
    warned: list[str] = []
    times = [m.time_ns for m in read_graph_messages(tmp_path / "in", warn=warned.append)]
    assert times and times == list(TIMES_NS[: len(times)]) and len(times) < len(TIMES_NS)
    assert any("does not open as a whole" in w for w in warned)
    last = f"{times[-1] // 10**9}.{times[-1] % 10**9:09d} s"
    assert any(f"cut off or damaged after /hydra/backend/dsg at {last}" in w for w in warned)


def test_bags_that_cannot_be_read_are_one_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with BagWriter(tmp_path / "chatter", "sqlite3") as bag:
        bag.write("/chatter", STRING, 1, string_message("no graphs here"))
    with pytest.raises(BeliefSceneError, match=r"no hydra_msgs/msg/DsgUpdate topic.*/chatter \(std_msgs/msg/String\)"):
        list(read_graph_messages(tmp_path / "chatter"))
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    assert main(["bag", str(tmp_path / "chatter"), "--out", str(tmp_path / "chatter")]) == 2
    assert "is the input bag" in capsys.readouterr().err and (tmp_path / "chatter" / "metadata.yaml").is_file()
    with pytest.raises(BeliefSceneError, match=r"broken: not a readable rosbag2 bag \(ReaderError: "):
        list(read_graph_messages(tmp_path / "broken"))
    code = main(["bag", str(tmp_path / "missing"), "--out", str(tmp_path / "out"), "--target", "lamp"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and "missing: not found" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


# --- the Foxglove view --------------------------------------------------------------------------------------


def _ws_connect(port: int) -> socket.socket:
    """A minimal RFC 6455 client: the handshake with Foxglove's subprotocol."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                  "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())  # fmt: skip
    head = b""
    while b"\r\n\r\n" not in head:
        head += sock.recv(1)
    assert head.startswith(b"HTTP/1.1 101"), head
    return sock


def _exact(sock: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = sock.recv(size - len(data))
        assert chunk, "the server closed the connection"
        data += chunk
    return data


def _ws_receive(sock: socket.socket) -> tuple[int, bytes]:
    """(opcode, payload) of one unmasked server frame."""
    first, second = _exact(sock, 2)
    size = second & 0x7F
    if size == 126:
        size = struct.unpack(">H", _exact(sock, 2))[0]
    elif size == 127:
        size = struct.unpack(">Q", _exact(sock, 8))[0]
    return first & 0x0F, _exact(sock, size)


def _ws_send_text(sock: socket.socket, text: str) -> None:
    data, mask = text.encode(), os.urandom(4)
    assert len(data) < 126
    sock.sendall(bytes([0x81, 0x80 | len(data)]) + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))


@pytest.fixture(scope="module")
def completion(predictor: Any) -> Any:
    from beliefscene.pipeline.complete import complete_scene

    scene = load_any(FIELD_TEST, Issues())
    return complete_scene(scene, predictor, open_vocabulary=False)  # the labels' meaning is not under test


def test_view_serves_foxglove_clients_and_records_mcap(tmp_path: Path, completion: Any, predictor: Any) -> None:
    from mcap.reader import make_reader

    from beliefscene.pipeline.view import PLAN_TOPIC as VIEW_PLAN
    from beliefscene.pipeline.view import SCENE_TOPIC, Viewer, view_markers

    markers, plan = view_markers(completion, "lamp", "lamp", predictor)
    viewer = Viewer(port=0, mcap=tmp_path / "view.mcap")
    try:
        viewer.show(markers, plan, "map", TIMES_NS[0])
        sock = _ws_connect(viewer.port)
        info = json.loads(_ws_receive(sock)[1])
        advertise = json.loads(_ws_receive(sock)[1])
        assert info["op"] == "serverInfo" and advertise["op"] == "advertise"
        channels = {c["topic"]: c for c in advertise["channels"]}
        assert channels[SCENE_TOPIC]["schemaName"] == "foxglove.SceneUpdate"
        assert channels[VIEW_PLAN]["encoding"] == "json"
        _ws_send_text(sock, json.dumps({"op": "subscribe", "subscriptions": [
            {"id": 7, "channelId": channels[VIEW_PLAN]["id"]}]}))  # fmt: skip
        for _ in range(50):  # the loop answers a new subscription within a poll
            if viewer._listener.asked.wait(0.1):
                break
        viewer.serve_pending()
        opcode, payload = _ws_receive(sock)
        assert opcode == 2 and payload[0] == 1  # binary frame, MessageData
        assert struct.unpack("<I", payload[1:5])[0] == 7
        assert json.loads(payload[13:]) == plan
        sock.close()
    finally:
        viewer.close()
    with (tmp_path / "view.mcap").open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        assert {s.name for s in summary.schemas.values()} == {"foxglove.SceneUpdate", "beliefscene.plan/1"}
        assert {c.topic for c in summary.channels.values()} == {SCENE_TOPIC, VIEW_PLAN}
        messages = list(reader.iter_messages())
    scenes = [m for _s, c, m in messages if c.topic == SCENE_TOPIC]
    assert scenes and scenes[0].log_time == TIMES_NS[0]
    for namespace in ("rooms", "objects", "blind", "blind_labels", "heatmap/lamp", "plan"):
        assert namespace.encode() in scenes[0].data
    assert next(json.loads(m.data) for _s, c, m in messages if c.topic == VIEW_PLAN) == plan


def test_view_command_runs_for_a_while_and_stops(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    save_scene(house(), tmp_path / "scene.json")
    code = main(["view", str(tmp_path / "scene.json"), "--port", "0", "--duration", "0.2",
                 "--mcap", str(tmp_path / "v.mcap"), "--class", "lamp", "--strict-labels"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "v.mcap").stat().st_size > 0
    assert main(["view", str(tmp_path / "scene.json"), "--class", "unicorn", "--port", "0"]) == 2
    assert "unicorn" in capsys.readouterr().err


def test_view_follows_a_hydra_zmq_stream(tmp_path: Path, predictor: Any) -> None:
    import threading

    import zmq
    from mcap.reader import make_reader

    from beliefscene.pipeline.view import SCENE_TOPIC, Viewer, run_view_stream

    graph, _ = scene_to_dsg(_grown(_building(), 2))
    context = zmq.Context()
    publisher = context.socket(zmq.PUB)
    port = publisher.bind_to_random_port("tcp://127.0.0.1")
    viewer = Viewer(port=0, mcap=tmp_path / "stream.mcap")
    done = threading.Event()

    def send() -> None:  # a Hydra publisher: the graph again and again (ZMQ drops what is sent before connecting)
        while not done.wait(0.2):
            publisher.send(graph.to_binary())

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    try:
        run_view_stream(viewer, f"tcp://127.0.0.1:{port}", None, "lamp", predictor, duration_s=2.0)
    finally:
        done.set()
        sender.join()
        viewer.close()
        publisher.close()
        context.term()
    with (tmp_path / "stream.mcap").open("rb") as stream:
        scenes = [m for _s, c, m in make_reader(stream).iter_messages() if c.topic == SCENE_TOPIC]
    assert scenes and all(b"heatmap/lamp" in m.data and b"rooms" in m.data for m in scenes)
