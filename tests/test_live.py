"""``beliefscene live`` as a real process on 127.0.0.1: graphs in with spark_dsg's sender (and raw
garbage), completed graphs out with spark_dsg's receiver, SIGTERM at the end. One process serves the
tests of this module (starting it loads torch and the model: seconds); every wait is bounded."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

spark_dsg = pytest.importorskip("spark_dsg")
zmq = pytest.importorskip("zmq")

from spark_dsg.zmq import DsgReceiver, DsgSender  # noqa: E402

from beliefscene.io.dsg_writer import predicted_nodes, scene_to_dsg  # noqa: E402
from dsg_graphs import L, free_port, hydra_graph, room_boxes  # noqa: E402

START_TIMEOUT_S = 60.0
ANSWER_TIMEOUT_S = 20.0
MAX_MESSAGE_BYTES = 1 << 20
"""live's ``--max-message-bytes`` here: above every graph of this module (the Matterport house: 71 kB)."""


def _bound(bind: Callable[[], Any]) -> Any:
    """``bind()`` again while the port is still held: ZMQ closes the previous test's socket on the same
    port in its I/O thread, after ``close`` returns."""
    deadline = time.monotonic() + 5.0
    while True:
        try:
            return bind()
        except zmq.ZMQError as error:
            if error.errno != zmq.EADDRINUSE or time.monotonic() > deadline:
                raise
            time.sleep(0.05)


@dataclass
class Live:
    process: subprocess.Popen[str]
    sub_port: int  # the test publishes here (binds), live connects
    receiver: Any  # spark_dsg receiver connected to live's --pub
    log: Path  # live's stdout and stderr


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    sub_port, pub_port = free_port(), free_port()
    log = tmp_path_factory.mktemp("live") / "stdout.txt"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    command = [sys.executable, "-m", "beliefscene.cli.main", "live", "--sub", f"tcp://127.0.0.1:{sub_port}",
               "--pub", f"tcp://127.0.0.1:{pub_port}", "--threads", "1",
               "--max-message-bytes", str(MAX_MESSAGE_BYTES)]  # fmt: skip
    with log.open("w") as out:
        process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, text=True, env=env)
    deadline = time.monotonic() + START_TIMEOUT_S
    while "live: ready" not in log.read_text():
        assert process.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "live did not start in time"
        time.sleep(0.1)
    receiver = DsgReceiver(f"tcp://127.0.0.1:{pub_port}")
    try:
        yield Live(process, sub_port, receiver, log)
    finally:
        process.send_signal(signal.SIGTERM)
        try:
            code = process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            raise
        text = log.read_text()
        receiver._socket.close(linger=0)
        assert code == 0 and "stopped after" in text, text
        assert "Traceback" not in text, text


def _answer(live: Live, send: Callable[[], None], accept: Callable[[Any], bool]) -> Any:
    """Send (repeatedly: a new subscriber misses the first messages) until an accepted graph comes back."""
    deadline = time.monotonic() + ANSWER_TIMEOUT_S
    while time.monotonic() < deadline:
        send()
        if live.receiver.recv(300) and accept(live.receiver.graph):
            return live.receiver.graph.clone()
    raise AssertionError("no accepted answer from live in time")


def _check_inside(graph: Any, expected_rooms: int) -> list[dict[str, Any]]:
    assert len(list(graph.get_layer(L.ROOMS).nodes)) == expected_rooms
    boxes = room_boxes(graph)
    nodes = predicted_nodes(graph)
    assert nodes
    for node in nodes:
        symbol = spark_dsg.NodeSymbol(node["id"][0], int(node["id"][1:]))
        parent = graph.get_node(symbol).get_parent()
        assert parent in boxes and boxes[parent].contains(np.asarray(node["position"], dtype=np.float64))
        assert graph.get_node(symbol).attributes.is_predicted
    return nodes


def _rooms(count: int) -> Callable[[Any], bool]:
    return lambda graph: len(list(graph.get_layer(L.ROOMS).nodes)) == count and bool(predicted_nodes(graph))


def test_garbage_then_a_good_graph(live: Live) -> None:
    context = zmq.Context.instance()
    raw = context.socket(zmq.PUB)
    raw.setsockopt(zmq.LINGER, 0)
    _bound(lambda: raw.bind(f"tcp://127.0.0.1:{live.sub_port}"))
    good = hydra_graph(3).to_binary()
    bad = [b"\x00garbage", good[: len(good) // 2]]  # not a graph; a cut-off graph
    deadline = time.monotonic() + ANSWER_TIMEOUT_S
    try:
        while live.log.read_text().count("not a Spark-DSG graph message") < 2:
            assert time.monotonic() < deadline, "live never reported the bad messages"
            for message in bad:
                raw.send(message)
                time.sleep(0.1)
        graph = _answer(live, lambda: raw.send(good), _rooms(3))
    finally:
        raw.close(linger=0)  # the next test binds the same port: live reconnects to a new sender
    _check_inside(graph, 3)
    text = live.log.read_text()
    assert "placed" in text and text.count("not a Spark-DSG graph message") == 2  # each distinct warning once


def test_matterport_house_graph_from_a_reconnected_sender(live: Live, shared_data: Path) -> None:
    from beliefscene.io.mp3d import load_house

    house = shared_data / "mp3d" / "17DRP5sb8fy.house"
    if not house.is_file():
        pytest.skip("the Matterport house is not present")
    graph, _ = scene_to_dsg(load_house(house))
    rooms = len(list(graph.get_layer(L.ROOMS).nodes))
    sender = _bound(lambda: DsgSender(f"tcp://127.0.0.1:{live.sub_port}"))
    try:
        answer = _answer(live, lambda: sender.send(graph), _rooms(rooms))
    finally:
        sender._socket.close(linger=0)
    nodes = _check_inside(answer, rooms)
    assert answer.num_nodes() == graph.num_nodes() + len(nodes)


def test_rooms_that_vanish_between_versions(live: Live) -> None:
    sender = _bound(lambda: DsgSender(f"tcp://127.0.0.1:{live.sub_port}"))
    try:
        _answer(live, lambda: sender.send(hydra_graph(4)), _rooms(4))
        answer = _answer(live, lambda: sender.send(hydra_graph(1)), _rooms(1))
    finally:
        sender._socket.close(linger=0)
    assert {n["room"] for n in _check_inside(answer, 1)} == {"R0"}
    assert "rooms R1, R2, R3 vanished" in live.log.read_text()


def test_after_a_flood_the_last_message_sent_is_completed(live: Live) -> None:
    """1 000 messages/s for 2 s: the reading thread keeps only the newest, so the graph live completes
    after the flood is the last one sent (within 1 s of the flood's end)."""
    sender = _bound(lambda: DsgSender(f"tcp://127.0.0.1:{live.sub_port}"))
    graph = hydra_graph(2)
    try:
        _answer(live, lambda: sender.send(graph), _rooms(2))  # connected both ways
        start = time.perf_counter()
        for k in range(2000):
            graph.metadata.add({"flood": k})
            time.sleep(max(0.0, start + k / 1000 - time.perf_counter()))
            sender.send(graph)
        end = time.monotonic()
        while time.monotonic() < end + 1.0:
            if live.receiver.recv(50) and live.receiver.graph.metadata.get().get("flood") == 1999:
                break
        else:
            raise AssertionError("the last message of the flood was not completed within 1 s")
    finally:
        sender._socket.close(linger=0)
    assert "dropped" in live.log.read_text()


def test_an_oversized_message_then_a_good_graph_is_answered(live: Live) -> None:
    """ZMQ drops a sender whose message is over ``--max-message-bytes`` and never connects to it again; live
    subscribes again, warns once, and answers the sender's next graph (issue 32: it used to go deaf)."""
    sender = _bound(lambda: DsgSender(f"tcp://127.0.0.1:{live.sub_port}"))
    try:
        _answer(live, lambda: sender.send(hydra_graph(2)), _rooms(2))  # connected both ways
        sender._socket.send(b"\x00" * (2 * MAX_MESSAGE_BYTES))
        answer = _answer(live, lambda: sender.send(hydra_graph(5)), _rooms(5))
    finally:
        sender._socket.close(linger=0)
    _check_inside(answer, 5)
    text = live.log.read_text()
    assert text.count(f"over --max-message-bytes {MAX_MESSAGE_BYTES}") == 1, text  # each distinct warning once
    assert f"--sub tcp://127.0.0.1:{live.sub_port}: the sender disconnected" in text  # the URL whole (tcp://)
