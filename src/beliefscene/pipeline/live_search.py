"""``beliefscene live ... --target LABEL``: a building search plan for every graph version (issue 34).

The planner (``LiveSearch``) runs beside ``pipeline.live``'s loop, in a process of its own for the command line
(``pipeline.live_process``: the completion holds Python's GIL, so a thread beside it plans at half speed) or in a
thread: completing a 50-room graph takes longer than the 200 ms between Hydra's versions at 5 Hz, planning it
far less. It reads the robot's graphs on a SUB socket of its own connected to ``--sub`` (the newest message
wins, as for completion: ``pipeline.live.Inbox``), and for each version:

- reads the robot's position from the graph's AGENTS layer (the agent node with the latest timestamp,
  ``robot_pose``), else the position last given on the request socket, else none (the plan starts in the
  first room);
- appends it to the path walked so far when it moved at least ``WALK_STEP_M`` (at most
  ``session.MAX_WALKED`` positions);
- gives the newer graph, the position and the walked path to a ``navigation.session.SearchSession``, whose
  plan lowers what the walk covered by Bayes' rule (``docs/navigation.md`` section 6);
- publishes the ``beliefscene.plan/1`` JSON (one frame, UTF-8) on ``--plan-pub`` (a PUB socket it binds).

The completed graph of the same message carries that plan in ``metadata["beliefscene"]["plan"]`` (the newest
plan when the planner skipped that message as stale: ``Plans``). The plan gains ``"live"``: ``version`` (the versions
the thread planned), ``position_source`` (``agents``, ``request`` or ``none``), ``agent_time_ns`` (the agent
node's timestamp, null without one), ``walked_positions`` (the path so far) and ``latency_ms`` (the message
had arrived whole -> the plan is published). A position in no room plans from the nearest room (a warning).

``--requests URL`` binds a request socket for ZMQ REQ clients (it answers as a REP socket does), served by
its own thread (``pipeline.live_requests``), that takes JSON requests: ``{"command": "status"}``,
``{"command": "set_target", "target": "towel"}``, ``{"command": "clear_target"}`` and
``{"command": "set_position", "position": [x, y, z]}`` (metres; null clears it). Every request gets exactly
one reply, ``{"ok": true, ...}`` or ``{"ok": false, "error": "URL (request): what is wrong"}``; garbage (not
one frame, too long, not UTF-8, not JSON, nested too deeply, wrong types, unknown commands or keys) is
answered with an error and changes nothing. A target change applies from the next version whose planning
has not begun (the reply names it); the label is read then (``targets.read_target``, which may load the
embedding model: seconds the first time), and a label nothing reads is dropped with a warning (``status``
says why). With ``--curve-keys`` both sockets are CURVE servers, as ``--pub``.
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
import time
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.io.dsg import spark
from beliefscene.navigation.planner import TIME_BUDGET_MS
from beliefscene.navigation.session import MAX_WALKED, SearchSession
from beliefscene.pipeline.live import (
    ALL_INTERFACES,
    MAX_MESSAGE_BYTES,
    POLL_MS,
    Inbox,
    LiveOptions,
    LiveState,
    _open,
    curve_keys,
    decode_message,
    lost_line,
    make_curve_server,
    subscriber,
)
from beliefscene.pipeline.live_requests import Control, Requests

WALK_STEP_M = 0.1
"""A position joins the walked path when it lies at least this far (metres) from the last one kept (the
coverage samples the path every 0.25 m)."""
PLANS_KEPT = 8
"""Plans remembered for ``LiveSearch.annotate`` (the completion loop lags the planning thread)."""
PLAN_KEY = "plan"
"""``metadata["beliefscene"][PLAN_KEY]`` of a published graph: its plan."""


@dataclass(frozen=True)
class SearchOptions:
    """What ``beliefscene live`` was asked for about the search (built by the command line)."""

    target: str | None = None
    """The label searched from the first version on (None: none until a request sets one)."""
    plan_pub: str | None = None
    """ZMQ URL the plan PUB socket binds (None: plans go in the graphs' metadata only)."""
    requests: str | None = None
    """ZMQ URL the request socket binds (REQ clients; None: no requests)."""
    max_message_bytes: int = MAX_MESSAGE_BYTES
    """Requests over it are refused by ZMQ (``ZMQ_MAXMSGSIZE``)."""
    time_budget_ms: float = TIME_BUDGET_MS
    """The planner's budget (``navigation.planner``)."""


@dataclass(frozen=True)
class RobotPose:
    """The robot's newest pose in a graph: position (metres) and the agent node's timestamp (ns)."""

    position: Vec3
    stamp_ns: int


def robot_pose(graph: Any) -> RobotPose | None:
    """The pose of the agent node with the latest timestamp in the graph's AGENTS layer (every partition: one
    per robot in Hydra's graphs), or None when it has none."""
    spark_dsg = spark()
    key = graph.get_layer_key(spark_dsg.DsgLayers.AGENTS)
    if key is None:
        return None
    newest: RobotPose | None = None
    for part in graph.layer_partitions:
        if part.id != key.layer:
            continue
        for node in part.nodes:
            attrs = node.attributes
            if isinstance(attrs, spark_dsg.AgentNodeAttributes):
                stamp = attrs.timestamp  # a datetime.timedelta
                ns = (stamp.days * 86_400 + stamp.seconds) * 1_000_000_000 + stamp.microseconds * 1000
                if newest is None or ns >= newest.stamp_ns:
                    position = (float(attrs.position[0]), float(attrs.position[1]), float(attrs.position[2]))
                    newest = RobotPose(position, ns)
    return newest


def nearest_room(scene: SceneGraph, point: Vec3) -> str:
    """The id of the room whose box lies nearest to ``point`` (3D distance to the box; the first if tied)."""

    def gap(room: Any) -> float:
        low, high = room.bounds.min, room.bounds.max
        return sum(max(lo - v, 0.0, v - hi) ** 2 for v, lo, hi in zip(point, low, high, strict=True))

    return min(scene.rooms, key=gap).id


class Plans:
    """The plans of the last ``PLANS_KEPT`` planned versions (None where a version got none), by their message's
    SHA-1 digest, shared by the planning and the completion threads."""

    def __init__(self) -> None:
        self._plans: OrderedDict[bytes, dict[str, Any] | None] = OrderedDict()
        self._lock = threading.Lock()

    def put(self, digest: bytes, plan: dict[str, Any] | None) -> None:
        with self._lock:
            self._plans[digest] = plan
            self._plans.move_to_end(digest)
            while len(self._plans) > PLANS_KEPT:
                self._plans.popitem(last=False)

    def annotate(self, graph: Any, message: bytes) -> str:
        """Put the plan of ``message`` (the newest version's when the planner skipped it as stale, or has not
        reached it yet) in the completed ``graph``'s metadata; the status line's part about it."""
        digest = hashlib.sha1(message).digest()
        with self._lock:
            plan = self._plans[digest] if digest in self._plans else next(reversed(self._plans.values()), None)
        _set_plan(graph, plan)
        if plan is None:
            return ""
        first = plan["rooms"][0]["name"] if plan["rooms"] else "none"
        return f", plan {plan['live']['version']} for {plan['target']}: first {first}"


class LiveSearch:
    """The search part of ``beliefscene live`` (see the module docstring): a thread that plans the newest graph
    of its own SUB socket, the plan socket and the request socket. ``open`` before the loop, ``annotate`` per
    completed version, ``close`` after."""

    def __init__(self, options: SearchOptions, predictor: Any, ontology: Any = None) -> None:
        if ontology is None:
            from beliefscene.ontology import default_ontology

            ontology = default_ontology()
        self.options, self._predictor, self._ontology = options, predictor, ontology
        self.control = Control(target=options.target)
        self.walked: list[Vec3] = []
        """The path walked so far, ``[n, 3]`` metres."""
        self.versions = 0
        """Graph versions planned (decoded messages; skipped ones do not count)."""
        self.state = LiveState()
        """The planning thread's counters and warnings (each distinct one printed once)."""
        self._session: SearchSession | None = None
        self._live: LiveOptions | None = None
        self._keys: tuple[bytes, bytes] | None = None
        self._context: Any = None
        self._publisher: Any = None
        self._requests: Requests | None = None
        self._inbox: Inbox | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="live-search", daemon=True)
        self._last: tuple[Any, ...] | None = None
        self._last_plan: dict[str, Any] | None = None
        self._last_read: tuple[bytes, Any, SceneGraph] | None = None
        self.plans = Plans()
        """The plans of the last versions, for ``annotate``."""
        self.on_plan: Callable[[bytes, dict[str, Any] | None], None] | None = None
        """Called with each planned version's message digest and plan (None: none), from the planning thread."""

    def warm_up(self) -> None:
        """Plan once in a two-room scene, so the first version does not pay for the first planning (imports,
        reading the target: seconds for a label the embedding model reads); an unreadable ``target`` fails
        here (``BeliefSceneError``)."""
        from beliefscene.core.scene import Bounds, ObjectNode, Room

        rooms = []
        for i, (kind, label) in enumerate((("bedroom", "bed"), ("living_room", "sofa"))):
            thing = ObjectNode(f"o{i}", label, (4.0 * i + 2, 1.5, 0.4), (1.0, 1.0, 0.8))
            rooms.append(Room(f"w{i}", Bounds((4.0 * i, 0.0, 0.0), (4.0 * i + 4, 3.0, 2.5)), kind, objects=(thing,)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            SearchSession(SceneGraph("warm-up", tuple(rooms)), self.options.target or "towel", None,
                          predictor=self._predictor, ontology=self._ontology).plan()  # fmt: skip

    def open(self, state: LiveState, context: Any, live: LiveOptions) -> None:
        """Bind the plan and request sockets on ``context`` (CURVE servers with ``live.curve_keys``, checked by the
        context's authenticator: ``pipeline.live.open_sockets``), connect a SUB socket of its own to
        ``live.sub``; one clear error when any fails. Starts the request and planning threads."""
        import zmq

        self._context, self._live = context, live
        self._keys = None if live.curve_keys is None else curve_keys(live.curve_keys)
        try:
            if self.options.plan_pub is not None:
                self._publisher = context.socket(zmq.PUB)
                self._publisher.setsockopt(zmq.LINGER, 0)
                if self._keys is not None:
                    make_curve_server(self._publisher, self._keys)
                _open(self._publisher.bind, self.options.plan_pub, "bind --plan-pub")
            if self.options.requests is not None:
                self._requests = Requests(self._router, self.control, self.options.requests)
            self._inbox = Inbox(subscriber(context, live.sub, live.max_message_bytes),
                                lambda: subscriber(context, live.sub, live.max_message_bytes))  # fmt: skip
        except BaseException:
            self.close()
            raise
        for flag, url in (("--plan-pub", self.options.plan_pub), ("--requests", self.options.requests)):
            if url is not None and url.startswith(ALL_INTERFACES) and self._keys is None:
                state.warn(f"{flag} {url} binds every network interface without --curve-keys: anyone on the "
                           "network can reach it; bind 127.0.0.1 or use --curve-keys")  # fmt: skip
        parts = [f"searching for {self.options.target}" if self.options.target else "no target yet"]
        parts += [f"plans on {self.options.plan_pub}"] if self.options.plan_pub else []
        parts += [f"requests on {self.options.requests}"] if self.options.requests else []
        print(f"live: {', '.join(parts)}", flush=True)
        if self._requests is not None:
            self._requests.start()
        self._inbox.start()
        self._thread.start()

    def _router(self) -> Any:
        """The ROUTER socket bound to ``--requests`` (``Requests``; a CURVE server with ``--curve-keys``)."""
        import zmq

        assert self.options.requests is not None
        socket = self._context.socket(zmq.ROUTER)
        try:
            socket.setsockopt(zmq.LINGER, 0)
            socket.setsockopt(zmq.MAXMSGSIZE, self.options.max_message_bytes)
            if self._keys is not None:
                make_curve_server(socket, self._keys)
            _open(socket.bind, self.options.requests, "bind --requests")
        except BaseException:
            socket.close(linger=0)
            raise
        return socket

    def _run(self) -> None:
        """The planning thread: plan the newest message until ``close``."""
        assert self._inbox is not None and self._live is not None
        while not self._stop.is_set():
            for problem in self._inbox.problems():
                self.state.warn(lost_line(problem, self._live))
            for problem in self._requests.problems() if self._requests is not None else ():
                self.state.warn(f"--requests {self.options.requests}: {problem}; bound again")
            taken = self._inbox.take(POLL_MS / 1000)
            if taken is not None:
                message, arrived, dropped = taken
                self.state.dropped += dropped
                self.plan_message(message, arrived)

    def plan_message(self, message: bytes, arrived: float | None = None) -> dict[str, Any] | None:
        """Decode one message, plan it and publish the plan; the plan, or None (no target, or a message or version
        that cannot be planned: counted and warned). ``arrived``: when the message had arrived whole
        (``time.perf_counter`` s; the plan's ``live.latency_ms`` counts from it). Never raises."""
        began = time.thread_time()
        try:
            return self._plan_message(message, time.perf_counter() if arrived is None else arrived)
        finally:
            with self.control.lock:
                self.control.planning_cpu_s += time.thread_time() - began

    def _plan_message(self, message: bytes, arrived: float) -> dict[str, Any] | None:
        try:
            read = self._read(message)
        except BeliefSceneError as error:
            self.state.skip(str(error))
            return None
        self.versions += 1
        try:
            plan = self._plan(*read)
        except Exception as error:  # a planner failure must not stop the thread: the next version is planned
            self.state.warn(f"a version not planned ({type(error).__name__}: {error})")
            plan = None
        if plan is not None:
            plan["live"]["latency_ms"] = round((time.perf_counter() - arrived) * 1000, 1)
        digest = hashlib.sha1(message).digest()
        self.plans.put(digest, plan)
        if self.on_plan is not None:
            self.on_plan(digest, plan)
        if plan is None:
            return None
        if self._publisher is not None:
            import zmq

            try:
                self._publisher.send(json.dumps(plan).encode("utf-8"))
            except zmq.ZMQError as error:
                self.state.warn(f"--plan-pub {self.options.plan_pub}: a plan could not be published ({error})")
        return plan

    def _read(self, message: bytes) -> tuple[Any, SceneGraph]:
        """The graph of a message and the scene read from it (labels mapped as for completion); the last ones
        again for the same message."""
        from beliefscene.io.dsg import from_dsg
        from beliefscene.ontology.resolve import resolve_labels

        if self._last_read is not None and self._last_read[0] == message:
            return self._last_read[1], self._last_read[2]
        source = self._live.sub if self._live is not None else "live"
        graph = decode_message(message, source)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # completion warns about the same graph
                scene, _ = resolve_labels(from_dsg(graph, "live", source), source=source)
        except BeliefSceneError as error:
            raise BeliefSceneError(f"a graph that cannot be planned, skipped ({error})") from None
        self._last_read = (message, graph, scene)
        return graph, scene

    def _plan(self, graph: Any, scene: SceneGraph) -> dict[str, Any] | None:
        """The plan of the next version (``self.versions``), or None without a target."""
        version = self.versions
        target, requested = self.control.take(version)
        pose = robot_pose(graph)
        position = pose.position if pose is not None else requested
        self._walk(position)
        plan = None if target is None else self._planned(scene, target, position)
        if plan is not None:
            source = "agents" if pose is not None else "request" if position is not None else "none"
            plan = {**plan, "live": {"version": version, "position_source": source,
                                     "agent_time_ns": None if pose is None else pose.stamp_ns,
                                     "walked_positions": len(self.walked)}}  # fmt: skip
        with self.control.lock:
            self.control.walked = len(self.walked)
            if plan is not None:
                self.control.last_plan = _summary(plan)
        return plan

    def annotate(self, graph: Any, message: bytes) -> str:
        """``Plans.annotate`` with this thread's plans."""
        return self.plans.annotate(graph, message)

    def _walk(self, position: Vec3 | None) -> None:
        """Append ``position`` to the walked path when it moved ``WALK_STEP_M`` from the last one kept."""
        if position is None or (self.walked and math.dist(self.walked[-1], position) < WALK_STEP_M):
            return
        if len(self.walked) >= MAX_WALKED:
            self.state.warn(f"the walked path reached {MAX_WALKED} positions; later ones are not added")
            return
        self.walked.append(position)

    def _planned(self, scene: SceneGraph, target: str, position: Vec3 | None) -> dict[str, Any] | None:
        """The plan for ``target`` from ``position`` on ``scene`` (the last one again when nothing changed), or
        None when there is none (warned). Warnings of the planner are not caught here (``catch_warnings`` is not
        thread-safe): they show as Python shows them, or in live's next status lines."""
        key = (id(scene), target, position, len(self.walked))
        if key == self._last and self._last_plan is not None:
            return self._last_plan
        plan = self._search(scene, target, position)
        self._last, self._last_plan = (key, plan) if plan is not None else (None, None)
        return plan

    def _search(self, scene: SceneGraph, target: str, position: Vec3 | None) -> dict[str, Any] | None:
        session = self._session
        try:
            if session is None or session.target != target:
                session = SearchSession(scene, target, position, predictor=self._predictor, ontology=self._ontology,
                                        time_budget_ms=self.options.time_budget_ms)  # fmt: skip
                self._session = session
        except BeliefSceneError as error:
            with self.control.lock:
                if self.control.target == target:
                    self.control.target, self.control.target_error = None, str(error)
            self.state.warn(f"target {target!r} dropped: {error}")
            return None
        session.walked = list(self.walked)
        session.observe(graph=scene, position=position)
        try:
            return session.plan()
        except BeliefSceneError as error:
            if position is None or not scene.rooms:
                self.state.warn(f"no plan for this version: {error}")
                return None
            room = nearest_room(scene, position)
            self.state.warn(f"{error}; planned from the nearest room {room}")
        session.start = room
        try:
            return session.plan()
        except BeliefSceneError as error:
            self.state.warn(f"no plan for this version: {error}")
            return None

    def close(self) -> None:
        """Stop the threads and close the sockets (the context is the loop's)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        if self._inbox is not None:
            self._inbox.stop()  # its socket is closed with the loop's context
            self._inbox = None
        if self._requests is not None:
            self._requests.stop()
            self._requests = None
        if self._publisher is not None:
            self._publisher.close(linger=0)
            self._publisher = None


def _summary(plan: dict[str, Any]) -> dict[str, Any]:
    """What ``status`` says of a plan: its version, target, start, first room and expected distance."""
    rooms = plan["rooms"]
    return {
        "version": plan["live"]["version"],
        "target": plan["target"],
        "start": plan["start"],
        "first_room": rooms[0]["id"] if rooms else None,
        "expected_distance": plan["expected_distance"],
        "published_at": time.time(),
    }


def _set_plan(graph: Any, plan: dict[str, Any] | None) -> None:
    """Put ``plan`` in ``metadata["beliefscene"]["plan"]`` of ``graph`` (None: remove one there)."""
    metadata = dict(graph.metadata.get())
    entry = metadata.get("beliefscene")
    if plan is None and not (isinstance(entry, dict) and PLAN_KEY in entry):
        return
    entry = dict(entry) if isinstance(entry, dict) else {}
    if plan is None:
        entry.pop(PLAN_KEY)
    else:
        entry[PLAN_KEY] = plan
    metadata["beliefscene"] = entry
    graph.metadata.set(metadata)
