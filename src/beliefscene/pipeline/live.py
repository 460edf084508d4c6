"""``beliefscene live --sub URL --pub URL``: complete a robot's scene graph as it grows.

Receives spark_dsg graphs on a ZMQ SUB socket that connects to ``--sub`` (Hydra's stream: the binary
messages of ``spark_dsg.zmq.DsgSender``), completes each new version with the model loaded once
(``dsg_write.complete_dsg``), and publishes the completed graph with a ``spark_dsg.zmq.DsgSender``
bound to ``--pub``, so any ``spark_dsg.zmq.DsgReceiver`` can read it.

- **Newest first**: after each version, every message that arrived meanwhile is read and only the
  newest is completed (the others are counted as dropped); the SUB queue holds at most
  ``RECEIVE_QUEUE`` messages.
- **Each message is a whole graph**, decoded on its own (``DynamicSceneGraph.from_binary``), so a
  malformed or cut-off message is skipped with a warning and never damages the next one; rooms and
  objects that appear, merge or vanish between versions need no bookkeeping.
- A message equal to the previous one is not completed again: the previous answer is re-published.
- Problems are warnings, each distinct one printed once; a version that cannot be completed is
  published unchanged. ZMQ reconnects to a sender that goes away and comes back.
- SIGINT and SIGTERM stop the loop between versions; the sockets are closed and the exit code is 0.

One status line per processed version: ``version N: R rooms, O objects, placed B blind nodes,
latency L ms`` (latency: newest message received -> completed graph published).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
import warnings
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

from beliefscene.composition.placement import count_placed
from beliefscene.core.errors import BeliefSceneError
from beliefscene.io.dsg import spark
from beliefscene.pipeline.complete import complete_dsg

RECEIVE_QUEUE = 4
"""ZMQ receive high-water mark of the SUB socket (messages); older ones are dropped by ZMQ."""
POLL_MS = 100
"""How often the loop looks at the stop flag while no message arrives."""
MAX_REMEMBERED_WARNINGS = 10_000
"""Distinct warnings remembered (each printed once); past it the memory is cleared."""


@dataclass
class LiveState:
    """What the loop keeps between versions: counters, the last message and answer, the room ids of
    the last version and the warnings already printed."""

    versions: int = 0
    dropped: int = 0
    last_message: bytes | None = None
    last_answer: Any = None
    rooms: set[str] = field(default_factory=set)
    seen: set[str] = field(default_factory=set)

    def warn(self, message: str) -> None:
        """Print a warning the first time it occurs (messages carry no version number, so a problem that
        repeats in every version is printed once)."""
        if message in self.seen:
            return
        if len(self.seen) >= MAX_REMEMBERED_WARNINGS:
            self.seen.clear()
        self.seen.add(message)
        print(f"warning: {message}", file=sys.stderr, flush=True)


@dataclass(frozen=True)
class Outcome:
    """One processed version: the graph to publish and its status line."""

    graph: Any
    line: str


def complete_message(message: bytes, predictor: Any, state: LiveState, source: str,
                     threshold: float | None = None, propose: str = "auto") -> Outcome | None:  # fmt: skip
    """Decode and complete one message; None when it is not a graph (warned). Updates ``state``."""
    spark_dsg = spark()
    version = state.versions
    if message == state.last_message and state.last_answer is not None:
        return Outcome(state.last_answer, f"version {version}: unchanged, previous answer re-published")
    try:
        graph = spark_dsg.DynamicSceneGraph.from_binary(message)
    except (ValueError, RuntimeError) as error:
        state.warn(f"{source}: not a Spark-DSG graph message, skipped ({error})")
        return None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            completed, completion = complete_dsg(graph, predictor, threshold, propose, "live", source)
        except BeliefSceneError as error:
            completed, completion = graph, None
            state.warn(f"a version published unchanged: {error}")
    for warning in caught:
        state.warn(str(warning.message))
    state.last_message, state.last_answer = message, completed
    if completion is None:
        state.rooms = set()
        return Outcome(completed, f"version {version}: not completed, published unchanged")
    rooms = {room.id for room in completion.completed.rooms}
    vanished = sorted(state.rooms - rooms)
    if vanished:
        state.warn(f"rooms {', '.join(vanished)} vanished; their predictions are gone")
    state.rooms = rooms
    placed, _ = count_placed(completion.completed)
    objects = completion.input.num_objects
    return Outcome(completed, f"version {version}: {len(rooms)} rooms, {objects} objects, placed {placed} blind nodes")


def _sockets(sub_url: str, pub_url: str) -> tuple[Any, Any, Any]:
    import zmq

    spark()
    from spark_dsg.zmq import DsgSender

    context = zmq.Context()
    receiver = context.socket(zmq.SUB)
    receiver.setsockopt(zmq.LINGER, 0)
    receiver.setsockopt(zmq.RCVHWM, RECEIVE_QUEUE)
    receiver.setsockopt_string(zmq.SUBSCRIBE, "")
    try:
        receiver.connect(sub_url)
    except zmq.ZMQError as error:
        context.destroy(linger=0)
        raise BeliefSceneError(f"cannot connect to --sub {sub_url}: {error}") from None
    try:
        sender = DsgSender(pub_url, context=context)
    except zmq.ZMQError as error:
        context.destroy(linger=0)
        raise BeliefSceneError(f"cannot bind --pub {pub_url}: {error}") from None
    sender._socket.setsockopt(zmq.LINGER, 0)  # spark_dsg's sender keeps its socket private; no lingering on exit
    return context, receiver, sender


def run_live(args: argparse.Namespace, predictor: Any) -> int:
    """The receive -> complete -> publish loop until SIGINT or SIGTERM (or ``--max-versions``)."""
    stop = {"now": False}

    def request_stop(signum: int, _frame: FrameType | None) -> None:
        stop["now"] = True

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    context, receiver, sender = _sockets(args.sub, args.pub)
    state = LiveState()
    print(f"live: ready ({predictor.source}); receiving from {args.sub}, publishing on {args.pub}", flush=True)
    try:
        while not stop["now"] and (args.max_versions is None or state.versions < args.max_versions):
            if not receiver.poll(POLL_MS):
                continue
            message, dropped = receiver.recv(), 0
            while receiver.poll(0):
                message, dropped = receiver.recv(), dropped + 1
            received = time.perf_counter()
            state.versions += 1
            state.dropped += dropped
            outcome = complete_message(message, predictor, state, args.sub, args.threshold, args.propose)
            if outcome is None:
                continue
            sender.send(outcome.graph, include_mesh=args.mesh)
            latency = (time.perf_counter() - received) * 1000
            skipped = f", dropped {dropped} stale" if dropped else ""
            print(f"{outcome.line}, latency {latency:.1f} ms{skipped}", flush=True)
    finally:
        context.destroy(linger=0)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print(f"stopped after {state.versions} versions ({state.dropped} stale versions dropped)", flush=True)
    return 0


def warm_up(predictor: Any) -> None:
    """Complete a one-room scene once, so the first real version does not pay for the first model call
    and the ontology loading (seconds)."""
    from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
    from beliefscene.pipeline.complete import complete_scene

    room = Room("warm-up", Bounds((0.0, 0.0, 0.0), (4.0, 3.0, 2.5)), "bedroom",
                objects=(ObjectNode("bed", "bed", (2.0, 2.0, 0.3), (1.6, 2.0, 0.6)),))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        complete_scene(SceneGraph("warm-up", (room,)), predictor)
