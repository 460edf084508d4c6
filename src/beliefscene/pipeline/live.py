"""``beliefscene live --sub URL --pub URL``: complete a robot's scene graph as it grows.

Receives spark_dsg graphs on a ZMQ SUB socket that connects to ``--sub`` (Hydra's stream: the binary
messages of ``spark_dsg.zmq.DsgSender``), completes each new version with the model loaded once
(``pipeline.complete.complete_dsg``), and publishes the completed graph on a PUB socket bound to ``--pub`` in
``DsgSender``'s wire format (one frame, ``graph.to_binary()``), so any ``spark_dsg.zmq.DsgReceiver``
can read it. The PUB socket is pyzmq's own, not a ``DsgSender``, so that CURVE can be set before it binds.

- **Newest first**: a thread reads every message as it arrives and keeps only the newest (the ones it
  replaces are counted as dropped), so a flood never fills ZMQ's queues and the last message sent is
  the one completed. Messages over ``--max-message-bytes`` are refused by ZMQ (``ZMQ_MAXMSGSIZE``).
- **Never deaf**: ZMQ drops a sender that sent a message over the limit and does not connect to it again;
  a socket error ends nothing either. Whenever the SUB socket loses its sender (socket monitor,
  ``EVENT_DISCONNECTED``) or fails, the reading thread replaces it by a new one connected to ``--sub``,
  which answers the next graph; it is reported once (a warning).
- **Each message is a whole graph**, checked by ``io.dsg_guard`` (JSON nesting, memory) and decoded on
  its own (``DynamicSceneGraph.from_binary``), so a malformed, cut-off or hostile message is skipped with
  a warning and never damages the next one; rooms and objects that appear, merge or vanish between
  versions need no bookkeeping. Only decoded messages count as versions; skipped ones are counted apart.
- A message equal to the previous one is not completed again: the previous answer is re-published.
- Problems are warnings, each distinct one printed once; a version that cannot be completed is
  published unchanged.
- ``--curve-keys DIR``: the PUB socket is a CURVE server (``DIR/server.key_secret``) that serves only the
  clients whose public keys lie in ``DIR/clients/*.key`` (``zmq.auth``); binding all interfaces
  without it prints a warning.
- SIGINT and SIGTERM stop the loop between versions; the sockets are closed and the exit code is 0.

One status line per processed version: ``version N: R rooms, O objects, placed B blind nodes,
latency L ms`` (latency: the newest message had arrived whole -> completed graph published).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, Protocol

from beliefscene.composition.compose import count_placed
from beliefscene.core.errors import BeliefSceneError, escape
from beliefscene.io.dsg import decode_error, spark
from beliefscene.io.dsg_guard import bounded_memory, check_json_depth
from beliefscene.pipeline.complete import complete_dsg

RECEIVE_QUEUE = 4
"""ZMQ receive high-water mark of the SUB socket (messages); the reading thread empties it at once."""
POLL_MS = 100
"""How often the loop and the reading thread look at the stop flag while no message arrives."""
MAX_REMEMBERED_WARNINGS = 10_000
"""Distinct warnings remembered (each printed once); past it the memory is cleared."""
MAX_MESSAGE_BYTES = 64 << 20
"""Default ``--max-message-bytes``: larger messages are refused by ZMQ (``ZMQ_MAXMSGSIZE``)."""
DISCONNECTED = "disconnected"
"""``Inbox.problems`` entry: the SUB socket lost its sender (ZMQ's ``EVENT_DISCONNECTED``)."""
RESUBSCRIBE_FAILED = "cannot subscribe again"
"""How an ``Inbox.problems`` entry starts when the new SUB socket could not be opened (tried again)."""
_DECODING = threading.Lock()
"""One decode at a time (the live search decodes in a thread of its own): ``bounded_memory`` sets the process's
``RLIMIT_AS`` and puts it back, which two decodes at once could leave set."""
ALL_INTERFACES = ("tcp://*:", "tcp://0.0.0.0:", "tcp://[::]:", "tcp://[*]:")
"""``--pub`` addresses that bind every network interface (a warning without ``--curve-keys``)."""


@dataclass(frozen=True)
class LiveOptions:
    """What ``beliefscene live`` was asked for (built by the command line)."""

    sub: str
    """ZMQ URL the SUB socket connects to (the robot's graphs)."""
    pub: str
    """ZMQ URL the PUB socket binds (the completed graphs)."""
    propose: str = "auto"
    """When to propose blind nodes from the ontology (``pipeline.complete.PROPOSE_MODES``)."""
    mesh: bool = False
    """Include the mesh in the published graphs."""
    max_versions: int | None = None
    """Stop after this many versions (None: at SIGINT or SIGTERM only)."""
    max_message_bytes: int = MAX_MESSAGE_BYTES
    """Larger messages are refused by ZMQ (``ZMQ_MAXMSGSIZE``)."""
    curve_keys: Path | None = None
    """Key folder that makes the PUB socket a CURVE server (``_curve_server``)."""


@dataclass
class LiveState:
    """What the loop keeps between versions: counters, the last message and answer, the room ids of
    the last version and the warnings already printed."""

    versions: int = 0
    skipped: int = 0
    dropped: int = 0
    last_message: bytes | None = None
    last_answer: Any = None
    rooms: set[str] = field(default_factory=set)
    seen: set[str] = field(default_factory=set)

    def warn(self, message: str) -> None:
        """Print a warning (control characters escaped) the first time it occurs (messages carry no version
        number, so a problem that repeats in every version is printed once)."""
        if message in self.seen:
            return
        if len(self.seen) >= MAX_REMEMBERED_WARNINGS:
            self.seen.clear()
        self.seen.add(message)
        print(f"warning: {escape(message)}", file=sys.stderr, flush=True)

    def skip(self, message: str) -> None:
        """Count a message that is not a usable graph and warn about it."""
        self.skipped += 1
        self.warn(message)


@dataclass(frozen=True)
class Outcome:
    """One processed version: the graph to publish and its status line."""

    graph: Any
    line: str


def decode_message(message: bytes, source: str) -> Any:
    """The spark_dsg graph of one message; a ``BeliefSceneError`` saying why when it is not one (nothing a
    message holds can crash the process or exhaust its memory: ``io.dsg_guard``)."""
    spark_dsg = spark()
    try:
        check_json_depth(message)
        with _DECODING, bounded_memory(len(message)):
            return spark_dsg.DynamicSceneGraph.from_binary(message)
    except Exception as error:  # the C++ decoder raises ValueError, IndexError, RuntimeError, MemoryError, ...
        reason = str(error) if isinstance(error, BeliefSceneError) else decode_error(error)
        raise BeliefSceneError(f"not a Spark-DSG graph message, skipped ({reason})", source) from None


def complete_message(
    message: bytes, predictor: Any, state: LiveState, source: str, propose: str = "auto"
) -> Outcome | None:
    """Decode and complete one message (the part of the loop after receiving it); None when it is skipped
    (warned, counted in ``state.skipped``). Updates ``state``; never raises for any message."""
    version = state.versions + 1
    if message == state.last_message and state.last_answer is not None:
        state.versions = version
        return Outcome(state.last_answer, f"version {version}: unchanged, previous answer re-published")
    try:
        graph = decode_message(message, source)
    except BeliefSceneError as error:
        state.skip(str(error))
        return None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            completed, completion = complete_dsg(graph, predictor, propose, "live", source)
        except BeliefSceneError as error:
            completed, completion = graph, None
            state.warn(f"a version published unchanged: {error}")
        except Exception as error:  # a damaged graph that decoded: skipped like one that did not
            state.skip(f"{source}: a graph message that cannot be read, skipped ({decode_error(error)})")
            return None
    for warning in caught:
        state.warn(str(warning.message))
    state.versions = version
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


class Inbox:
    """The newest message of a SUB socket, read by a thread as soon as it arrives; the socket belongs to
    the thread from ``start`` on. When the socket loses its sender (ZMQ does not connect again to a
    sender it dropped for a message over ``ZMQ_MAXMSGSIZE``) or fails, the thread replaces it by
    ``subscribe()``, a new connected SUB socket, and keeps why for ``problems``."""

    def __init__(self, socket: Any, subscribe: Callable[[], Any]) -> None:
        self._socket = socket
        self._subscribe = subscribe
        self._ready = threading.Condition()
        self._newest: tuple[bytes, float] | None = None
        self._replaced = 0
        self._problems: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="live-inbox", daemon=True)

    def _read(self) -> None:
        import zmq

        monitor = self._watch()
        while not self._stop.is_set():
            try:
                lost = self._receive(monitor)
            except zmq.ZMQError as error:
                lost = f"a socket error ({error})"
            if lost is not None:
                monitor = self._replace(monitor, lost)

    def _watch(self) -> Any:
        """The monitor socket of the SUB socket (disconnections only) and a poller over both."""
        import zmq

        monitor = self._socket.get_monitor_socket(zmq.EVENT_DISCONNECTED)
        self._poller = zmq.Poller()
        self._poller.register(self._socket, zmq.POLLIN)
        self._poller.register(monitor, zmq.POLLIN)
        return monitor

    def _receive(self, monitor: Any) -> str | None:
        """Wait up to ``POLL_MS`` for a message (kept as the newest); why the socket is lost, or None."""
        import zmq
        from zmq.utils.monitor import recv_monitor_message

        events = dict(self._poller.poll(POLL_MS))
        if self._socket in events:
            arrived = time.perf_counter()
            message = self._socket.recv()
            with self._ready:
                self._replaced += self._newest is not None
                self._newest = (message, arrived)
                self._ready.notify()
        if monitor in events and recv_monitor_message(monitor)["event"] == zmq.EVENT_DISCONNECTED:
            return DISCONNECTED
        return None

    def _replace(self, monitor: Any, why: str) -> Any:
        """Close the SUB socket and its monitor, open a new one (retried until it opens or ``stop``); the new
        socket's monitor (None after ``stop``)."""
        import zmq

        with contextlib.suppress(zmq.ZMQError):  # a failed socket may refuse this too; it is closed anyway
            self._socket.disable_monitor()
        monitor.close(linger=0)
        self._socket.close(linger=0)
        with self._ready:
            self._problems.append(why)
        while not self._stop.is_set():
            try:
                self._socket = self._subscribe()
                return self._watch()
            except (BeliefSceneError, zmq.ZMQError) as error:
                with self._ready:
                    self._problems.append(f"{RESUBSCRIBE_FAILED} ({error}); retrying")
                self._stop.wait(POLL_MS / 1000)
        return None

    def start(self) -> None:
        self._thread.start()

    def take(self, timeout_s: float) -> tuple[bytes, float, int] | None:
        """``(message, arrival time (perf_counter s), messages it replaced)``, or None after ``timeout_s``."""
        with self._ready:
            if self._newest is None:
                self._ready.wait(timeout_s)
            if self._newest is None:
                return None
            (message, arrived), replaced = self._newest, self._replaced
            self._newest, self._replaced = None, 0
        return message, arrived, replaced

    def problems(self) -> list[str]:
        """Why the SUB socket was replaced since the last call (``DISCONNECTED`` or a socket error)."""
        with self._ready:
            problems, self._problems = self._problems, []
        return problems

    def stop(self) -> None:
        """Stop the thread (within ``POLL_MS``); the socket can then be closed."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()


def curve_keys(folder: Path) -> tuple[bytes, bytes]:
    """The server's ``(public, secret)`` CURVE keys of ``folder/server.key_secret`` (``folder/clients`` must
    exist); one clear error otherwise."""
    import zmq.auth

    secret, clients = folder / "server.key_secret", folder / "clients"
    if not secret.is_file() or not clients.is_dir():
        raise BeliefSceneError("expected server.key_secret and a clients/ folder of *.key files", folder)
    try:
        public_key, secret_key = zmq.auth.load_certificate(secret)
    except (OSError, ValueError) as error:
        raise BeliefSceneError(f"not a CURVE key file ({error})", secret) from None
    if secret_key is None:
        raise BeliefSceneError("holds no secret key", secret)
    return public_key, secret_key


def make_curve_server(socket: Any, keys: tuple[bytes, bytes]) -> None:
    """Make ``socket`` a CURVE server with ``keys`` (``curve_keys``); its context's authenticator decides."""
    socket.curve_publickey, socket.curve_secretkey, socket.curve_server = keys[0], keys[1], True


def _curve_server(socket: Any, context: Any, folder: Path) -> Any:
    """Make ``socket`` a CURVE server with ``folder/server.key_secret`` that accepts the clients whose
    public keys lie in ``folder/clients``; returns the running authenticator of ``context`` (it serves every
    CURVE server socket of the context; stop it before closing)."""
    keys = curve_keys(folder)
    authenticator = curve_authenticator(context, folder)
    make_curve_server(socket, keys)
    return authenticator


def curve_authenticator(context: Any, folder: Path) -> Any:
    """The running authenticator of ``context`` that accepts the clients whose public keys lie in
    ``folder/clients``, for every CURVE server socket of the context (stop it before closing)."""
    from zmq.auth.thread import ThreadAuthenticator

    authenticator = ThreadAuthenticator(context)
    authenticator.start()
    authenticator.configure_curve(domain="*", location=str(folder / "clients"))
    return authenticator


@dataclass
class Sockets:
    """The ZMQ context, the first SUB socket (``--sub``; ``Inbox`` may replace it), the PUB socket (``--pub``)
    and the CURVE authenticator."""

    context: Any
    receiver: Any
    publisher: Any
    authenticator: Any = None

    def close(self) -> None:
        if self.authenticator is not None:
            self.authenticator.stop()
        self.context.destroy(linger=0)


def subscriber(context: Any, url: str, max_message_bytes: int = MAX_MESSAGE_BYTES) -> Any:
    """A SUB socket connected to ``url`` that takes every message of at most ``max_message_bytes``."""
    import zmq

    socket = context.socket(zmq.SUB)
    try:
        socket.setsockopt(zmq.LINGER, 0)
        socket.setsockopt(zmq.RCVHWM, RECEIVE_QUEUE)
        # ZMQ's I/O thread keeps only the newest message (graphs are one frame): a flood drains at wire
        # speed instead of queueing behind the reader, so the last message sent is the one completed
        socket.setsockopt(zmq.CONFLATE, 1)
        socket.setsockopt(zmq.MAXMSGSIZE, max_message_bytes)
        socket.setsockopt_string(zmq.SUBSCRIBE, "")
        _open(socket.connect, url, "connect to --sub")
    except BaseException:
        socket.close(linger=0)
        raise
    return socket


def open_sockets(sub_url: str, pub_url: str, max_message_bytes: int = MAX_MESSAGE_BYTES,
                 curve_keys: str | Path | None = None) -> Sockets:  # fmt: skip
    """Connect the SUB socket (at most ``max_message_bytes`` per message) and bind the PUB socket (a CURVE
    server when ``curve_keys`` is a key folder); one clear error when either fails."""
    import zmq

    context = zmq.Context()
    sockets = Sockets(context, None, context.socket(zmq.PUB))
    try:
        sockets.receiver = subscriber(context, sub_url, max_message_bytes)
        sockets.publisher.setsockopt(zmq.LINGER, 0)
        if curve_keys is not None:
            sockets.authenticator = _curve_server(sockets.publisher, context, Path(curve_keys))
        _open(sockets.publisher.bind, pub_url, "bind --pub")
    except BaseException:
        sockets.close()
        raise
    return sockets


def _open(action: Callable[[str], Any], url: str, what: str) -> None:
    """``action(url)`` (a socket's ``connect`` or ``bind``); a ``BeliefSceneError`` naming ``what`` on failure."""
    import zmq

    try:
        action(url)
    except zmq.ZMQError as error:
        raise BeliefSceneError(f"cannot {what} {url}: {error}") from None


class Search(Protocol):
    """What the loop asks of the live search (``pipeline.live_search.LiveSearch``, in a thread, or
    ``pipeline.live_process.SearchProcess``), which plans beside the loop on a SUB socket of its own."""

    def open(self, state: LiveState, context: Any, options: LiveOptions) -> None:
        """Open its sockets on ``context`` (``options``: ``--sub``, CURVE keys, message limit) and start."""

    def annotate(self, graph: Any, message: bytes) -> str:
        """Put the plan of ``message`` in the completed ``graph``'s metadata; a status-line part."""

    def close(self) -> None:
        """Stop and close its sockets (before the context is destroyed)."""


def run_live(options: LiveOptions, predictor: Any, search: Search | None = None) -> int:
    """The receive -> complete -> publish loop until SIGINT or SIGTERM (or ``options.max_versions``); ``search``
    plans each version in a thread of its own, and its plan goes in the completed graph's metadata
    (``pipeline.live_search``)."""
    import zmq

    stop = {"now": False}

    def request_stop(signum: int, _frame: FrameType | None) -> None:
        stop["now"] = True

    sockets = open_sockets(options.sub, options.pub, options.max_message_bytes, options.curve_keys)
    state = LiveState()
    try:
        if search is not None:
            search.open(state, sockets.context, options)
    except BaseException:
        sockets.close()
        raise
    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    inbox = Inbox(sockets.receiver, lambda: subscriber(sockets.context, options.sub, options.max_message_bytes))
    if options.pub.startswith(ALL_INTERFACES) and options.curve_keys is None:
        state.warn(f"--pub {options.pub} binds every network interface without --curve-keys: anyone on the "
                   "network can read the completed graphs; bind 127.0.0.1 or use --curve-keys")  # fmt: skip
    print(f"live: ready ({predictor.source}); receiving from {options.sub}, publishing on {options.pub}", flush=True)
    inbox.start()
    try:
        while not stop["now"] and (options.max_versions is None or state.versions < options.max_versions):
            for problem in inbox.problems():
                state.warn(lost_line(problem, options))
            taken = inbox.take(POLL_MS / 1000)
            if taken is None:
                continue
            message, arrived, dropped = taken
            state.dropped += dropped
            outcome = complete_message(message, predictor, state, options.sub, options.propose)
            if outcome is None:
                continue
            planned = search.annotate(outcome.graph, message) if search is not None else ""
            try:
                sockets.publisher.send(outcome.graph.to_binary(include_mesh=options.mesh))
            except zmq.ZMQError as error:
                state.warn(f"--pub {options.pub}: a completed version could not be published ({error})")
                continue
            latency = (time.perf_counter() - arrived) * 1000
            skipped = f", dropped {dropped} stale" if dropped else ""
            print(f"{outcome.line}{planned}, latency {latency:.1f} ms{skipped}", flush=True)
    finally:
        inbox.stop()
        if search is not None:
            search.close()
        sockets.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print(f"stopped after {state.versions} versions ({state.skipped} messages skipped, "
          f"{state.dropped} stale messages dropped)", flush=True)  # fmt: skip
    return 0


def lost_line(problem: str, options: LiveOptions) -> str:
    """The warning for one ``Inbox.problems`` entry: what happened to the SUB socket, and that it was replaced."""
    if problem.startswith(RESUBSCRIBE_FAILED):
        return f"--sub {options.sub}: {problem}"
    if problem == DISCONNECTED:
        problem = (f"the sender disconnected (it stopped, or it sent a message over --max-message-bytes "
                   f"{options.max_message_bytes}, which ZMQ refuses by dropping the sender)")  # fmt: skip
    return f"--sub {options.sub}: {problem}; subscribed again, the next graph is answered"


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
