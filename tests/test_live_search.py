"""``live --target``: the search plan of every graph version, on its own socket and in the graph's metadata,
and the request socket (issue 34 item 2). ``run_live`` runs in pytest's main thread (it installs the SIGTERM
handler that stops it) while a driver thread plays Hydra (spark_dsg's ``DsgSender`` binds, ``DsgReceiver``
connects) and the robot's operator (a REQ socket); every wait is bounded, and the driver always ends the
loop with SIGTERM."""

from __future__ import annotations

import datetime
import json
import os
import random
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

spark_dsg = pytest.importorskip("spark_dsg")
zmq = pytest.importorskip("zmq")

from spark_dsg.zmq import DsgReceiver, DsgSender  # noqa: E402

from beliefscene.pipeline.live import LiveOptions, run_live  # noqa: E402
from beliefscene.pipeline.live_process import SearchProcess  # noqa: E402
from beliefscene.pipeline.live_requests import MAX_REQUEST_BYTES, Control, Requests, answer  # noqa: E402
from beliefscene.pipeline.live_search import LiveSearch, SearchOptions, robot_pose  # noqa: E402
from dsg_graphs import L, S, free_port, hydra_graph  # noqa: E402

TIMEOUT_S = 30.0
URL = "tcp://127.0.0.1:{}"


@pytest.fixture(scope="module")
def predictor() -> Any:
    from beliefscene.learning.inference import load_run

    return load_run(None)


def _walk_to(graph: Any, k: int, position: tuple[float, float, float]) -> None:
    """Add the robot's ``k``-th pose (timestamp ``k`` s) to the graph's AGENTS layer."""
    agent = spark_dsg.AgentNodeAttributes()
    agent.position = np.array(position)
    agent.timestamp = datetime.timedelta(seconds=k)
    graph.add_node(graph.get_layer_key(L.AGENTS).layer, S("a", k), agent, ord("a"))


class Robot:
    """The driver's side: Hydra's sender, a receiver of the completed graphs, a subscriber to the plans and a
    REQ socket for requests."""

    def __init__(self, ports: dict[str, int]) -> None:
        self.context = zmq.Context()
        self.sender = DsgSender(URL.format(ports["sub"]))
        self.receiver = DsgReceiver(URL.format(ports["pub"]))
        self.plans = self.context.socket(zmq.SUB)
        self.plans.setsockopt(zmq.LINGER, 0)
        self.plans.setsockopt_string(zmq.SUBSCRIBE, "")
        self.plans.connect(URL.format(ports["plan"]))
        self.requests = self.context.socket(zmq.REQ)
        self.requests.setsockopt(zmq.LINGER, 0)
        self.requests.connect(URL.format(ports["requests"]))

    def plan_for(self, graph: Any, accept: Callable[[dict[str, Any]], bool]) -> dict[str, Any]:
        """Send ``graph`` (again every 0.3 s: a new subscriber misses the first messages) until an accepted plan
        arrives."""
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            self.sender.send(graph)
            if self.plans.poll(300):
                plan = json.loads(self.plans.recv())
                if accept(plan):
                    return dict(plan)
        raise AssertionError("no accepted plan from live in time")

    def annotated(self, graph: Any) -> dict[str, Any]:
        """Send ``graph`` until a completed graph with a plan in its metadata comes back; that plan."""
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            self.sender.send(graph)
            if self.receiver.recv(300) and (plan := self.receiver.graph.metadata.get()["beliefscene"].get("plan")):
                return dict(plan)
        raise AssertionError("no completed graph with a plan from live in time")

    def request(self, message: dict[str, Any]) -> dict[str, Any]:
        self.requests.send(json.dumps(message).encode())
        assert self.requests.poll(int(TIMEOUT_S * 1000)), "no reply"
        return dict(json.loads(self.requests.recv()))

    def close(self) -> None:
        self.sender._socket.close(linger=0)
        self.receiver._socket.close(linger=0)
        self.context.destroy(linger=0)


def _drive(predictor: Any, target: str | None, scenario: Callable[[Robot], None], process: bool = False) -> None:
    """Run live with search in this thread and ``scenario`` in another, which stops live with SIGTERM; the search
    plans in a thread (``LiveSearch``) or, with ``process``, in a process of its own as the CLI runs it."""
    ports = {name: free_port() for name in ("sub", "pub", "plan", "requests")}
    options = LiveOptions(URL.format(ports["sub"]), URL.format(ports["pub"]), max_message_bytes=1 << 20)
    wanted = SearchOptions(target, URL.format(ports["plan"]), URL.format(ports["requests"]), 1 << 20)
    search = SearchProcess(wanted, threads=1) if process else LiveSearch(wanted, predictor)
    failure: list[BaseException] = []
    default = signal.getsignal(signal.SIGTERM)

    def driver() -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while signal.getsignal(signal.SIGTERM) is default and time.monotonic() < deadline:
            time.sleep(0.01)  # until run_live's handler is in place
        robot = Robot(ports)
        try:
            scenario(robot)
        except BaseException as error:
            failure.append(error)
        finally:
            robot.close()
            os.kill(os.getpid(), signal.SIGTERM)

    thread = threading.Thread(target=driver, daemon=True)
    thread.start()
    assert run_live(options, predictor, search) == 0
    thread.join(TIMEOUT_S)
    if failure:
        raise failure[0]


def test_a_plan_per_version_from_the_agents_pose_in_the_plan_socket_and_the_metadata(predictor: Any) -> None:
    graph = hydra_graph(3)  # R0, R1, R2: 4 m x 4 m side by side along x
    seen: dict[str, Any] = {}

    def scenario(robot: Robot) -> None:
        _walk_to(graph, 1, (6.0, 2.0, 0.5))  # in R1
        seen["first"] = robot.plan_for(graph, lambda p: p["start"] == [6.0, 2.0, 0.5])
        seen["metadata"] = robot.annotated(graph)
        _walk_to(graph, 2, (10.0, 2.0, 0.5))  # walked on into R2
        seen["second"] = robot.plan_for(graph, lambda p: p["start"] == [10.0, 2.0, 0.5])
        _walk_to(graph, 3, (10.0, 30.0, 0.5))  # in no room: planned from the nearest, R2
        seen["outside"] = robot.plan_for(graph, lambda p: p["live"]["agent_time_ns"] == 3_000_000_000)

    _drive(predictor, "towel", scenario)
    first, second = seen["first"], seen["second"]
    assert first["format"] == "beliefscene.plan/1" and first["target"] == "towel" and first["class"] == "towel"
    assert first["start_room"] == "R1" and first["live"]["position_source"] == "agents"
    assert {r["id"] for r in first["rooms"]} == {"R0", "R1", "R2"}
    assert seen["metadata"]["format"] == "beliefscene.plan/1" and seen["metadata"]["target"] == "towel"
    assert second["start_room"] == "R2" and second["live"]["version"] > first["live"]["version"]
    assert second["coverage"]["walked_positions"] == second["live"]["walked_positions"] == 2
    assert seen["outside"]["start_room"] == "R2"


def test_a_target_change_by_request_applies_from_the_next_version_in_the_planning_process(predictor: Any) -> None:
    graph = hydra_graph(2)
    graph.remove_node(S("a", 0))  # no agent: the position comes from the request
    replies: dict[str, Any] = {}
    received: list[dict[str, Any]] = []

    def scenario(robot: Robot) -> None:
        replies["before"] = robot.request({"command": "status"})
        replies["position"] = robot.request({"command": "set_position", "position": [6.0, 1.0, 0.0]})
        replies["sink"] = robot.request({"command": "set_target", "target": "sink"})
        received.append(robot.plan_for(graph, lambda p: True))
        replies["towel"] = robot.request({"command": "set_target", "target": "towel"})
        applies = replies["towel"]["applies_from_version"]
        while not received or received[-1]["live"]["version"] < applies + 1:
            received.append(robot.plan_for(graph, lambda p: True))
        replies["clear"] = robot.request({"command": "clear_target"})
        replies["status"] = robot.request({"command": "status"})

    _drive(predictor, None, scenario, process=True)
    assert replies["before"]["ok"] and replies["before"]["target"] is None and replies["before"]["last_plan"] is None
    assert replies["position"]["ok"] and replies["position"]["position"] == [6.0, 1.0, 0.0]
    applies = replies["towel"]["applies_from_version"]
    assert [p["live"]["version"] for p in received] == sorted({p["live"]["version"] for p in received})
    for plan in received:  # every version before the change plans the sink, every one from it the towel
        assert plan["target"] == ("towel" if plan["live"]["version"] >= applies else "sink"), plan["live"]
        assert plan["live"]["position_source"] == "request" and plan["start_room"] == "R1"
    assert received[0]["live"]["version"] < applies <= received[-1]["live"]["version"]
    assert replies["clear"]["ok"] and replies["status"]["target"] is None
    assert replies["status"]["last_plan"]["target"] == "towel"


HOSTILE = [
    [b""], [b"\xff\xfe\x00binary"], [b"not json"], [b"[" * 100_000], [b"1" * 5000], [b"null"], [b"[]"],
    [b'"status"'], [b'{"command": 1}'], [b'{"command": "launch"}'], [b'{"command": "status", "x": 1}'],
    [b'{"command": "set_target"}'], [b'{"command": "set_target", "target": 5}'],
    [b'{"command": "set_target", "target": "123"}'], [b'{"command": "set_target", "target": "a\\nb"}'],
    [json.dumps({"command": "set_target", "target": "x" * 500}).encode()],
    [b'{"command": "set_position", "position": [1, 2]}'], [b'{"command": "set_position", "position": [1, 2, NaN]}'],
    [b'{"command": "set_position", "position": [true, 2, 3]}'], [b'{"command": "set_position", "position": "here"}'],
    [b"{" + b" " * MAX_REQUEST_BYTES + b"}"], [b'{"command": "status"}', b"second frame"],
]  # fmt: skip


def test_hostile_requests_get_one_error_reply_each_and_change_nothing() -> None:
    control = Control(target="towel", position=(1.0, 2.0, 0.0))
    for frames in HOSTILE:
        reply = answer(frames, control, "tcp://127.0.0.1:1")
        assert reply["ok"] is False and reply["error"].startswith("tcp://127.0.0.1:1 (request): "), (frames, reply)
        assert "\n" not in reply["error"]
    assert control.target == "towel" and control.position == (1.0, 2.0, 0.0)
    assert control.refused == control.requests == len(HOSTILE)

    context = zmq.Context()
    url = URL.format(free_port())

    def bind() -> Any:
        rep = context.socket(zmq.ROUTER)
        rep.setsockopt(zmq.MAXMSGSIZE, 1 << 20)
        rep.bind(url)
        return rep

    requests = Requests(bind, control, url)
    requests.start()
    try:
        greedy = context.socket(zmq.REQ)  # a message over ZMQ_MAXMSGSIZE: ZMQ drops this client, no reply
        greedy.setsockopt(zmq.LINGER, 0)
        greedy.connect(url)
        greedy.send(b"x" * (2 << 20))
        dealer = context.socket(zmq.DEALER)  # no REQ envelope: nothing to answer, dropped
        dealer.setsockopt(zmq.LINGER, 0)
        dealer.connect(url)
        dealer.send(b'{"command": "status"}')
        client = context.socket(zmq.REQ)
        client.setsockopt(zmq.LINGER, 0)
        client.connect(url)
        rng = random.Random(0)
        for frames in HOSTILE:
            with socket.create_connection(("127.0.0.1", int(url.rsplit(":", 1)[1]))) as raw:  # not ZMTP at all
                raw.sendall(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 2000))))
            client.send_multipart(frames)
            assert client.poll(int(TIMEOUT_S * 1000)), frames
            assert json.loads(client.recv())["ok"] is False
        client.send(b'{"command": "set_target", "target": "mug"}')
        assert client.poll(int(TIMEOUT_S * 1000))
        reply = json.loads(client.recv())
        assert reply["ok"] and reply["target"] == "mug" and reply["applies_from_version"] == 1
    finally:
        requests.stop()
        context.destroy(linger=0)
    assert requests.problems() == [] and control.refused >= 2 * len(HOSTILE)


def test_robot_pose_is_the_newest_agent_node() -> None:
    graph = hydra_graph(1)
    assert robot_pose(graph) is not None  # the fixture's agent, timestamp 0
    for k, x in ((3, 3.0), (1, 1.0), (2, 2.0)):
        _walk_to(graph, k, (x, 1.0, 0.0))
    pose = robot_pose(graph)
    assert pose is not None and pose.position == (3.0, 1.0, 0.0) and pose.stamp_ns == 3_000_000_000
    assert robot_pose(spark_dsg.DynamicSceneGraph()) is None


@pytest.fixture(autouse=True)
def _no_leftover_handler() -> Iterator[None]:
    before = signal.getsignal(signal.SIGTERM)
    yield
    assert signal.getsignal(signal.SIGTERM) is before
