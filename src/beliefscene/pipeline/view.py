"""``beliefscene view SCENE | --sub URL``: the Belief Scene Graph live in Foxglove (``foxglove-sdk``).

A Foxglove WebSocket server (``--host``, default 127.0.0.1, ``--port``, default 8765; open Foxglove and
connect to ``ws://HOST:PORT``) serves two channels: ``/beliefscene/scene`` (``foxglove.SceneUpdate``: one
scene entity per marker namespace of ``figures.markers``: rooms, observed objects, blind nodes with their
probability, the heatmap of ``--class`` or of the placed classes, the search plan of ``--target`` and the
rooms it cannot reach) and ``/beliefscene/plan`` (the ``beliefscene.plan/1`` JSON). ``--mcap FILE`` records
the same stream into an MCAP file Foxglove opens. A scene file is completed once and shown until
Ctrl-C (sent again to every client that subscribes); ``--sub URL`` completes each graph a Hydra ZMQ
publisher sends (as ``live`` does) and shows every version. See ``docs/ros2.md``.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from beliefscene.core.completion import Completion
from beliefscene.core.errors import BeliefSceneError
from beliefscene.figures.markers import Marker, heatmap_classes, scene_markers, yaw_quaternion
from beliefscene.navigation.search import PLAN_FORMAT

SCENE_TOPIC = "/beliefscene/scene"
PLAN_TOPIC = "/beliefscene/plan"
DEFAULT_PORT = 8765
POLL_S = 0.1
"""How often the loop looks for a stop, a subscription to answer or a new graph."""


def foxglove_module() -> Any:
    """The ``foxglove`` package (foxglove-sdk), or one clear error when the ``[ros]`` extra is not installed."""
    try:
        import foxglove
        import foxglove.channels
        import foxglove.messages
    except ImportError:
        raise BeliefSceneError("the viewer needs foxglove-sdk: pip install 'beliefscene[ros]'") from None
    return foxglove


def _colour(messages: Any, rgba: Sequence[float]) -> Any:
    return messages.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _pose(messages: Any, position: Sequence[float], yaw: float = 0.0) -> Any:
    x, y, z, w = yaw_quaternion(yaw)
    return messages.Pose(position=messages.Vector3(x=position[0], y=position[1], z=position[2]),
                         orientation=messages.Quaternion(x=x, y=y, z=z, w=w))  # fmt: skip


def _cubes(messages: Any, marker: Marker) -> list[Any]:
    size = messages.Vector3(x=marker.scale[0], y=marker.scale[1], z=marker.scale[2])
    if marker.kind == "cube":
        return [messages.CubePrimitive(pose=_pose(messages, marker.position, marker.yaw), size=size,
                                       color=_colour(messages, marker.color))]  # fmt: skip
    colours = marker.colors or (marker.color,) * len(marker.points)
    return [messages.CubePrimitive(pose=_pose(messages, p), size=size, color=_colour(messages, c))
            for p, c in zip(marker.points, colours, strict=True)]  # fmt: skip


def scene_update(markers: Sequence[Marker], frame_id: str, time_ns: int) -> Any:
    """A ``foxglove.SceneUpdate`` of the markers: one entity per namespace (id = the namespace), boxes and
    cell lists as cubes, line strips as lines, texts as billboard texts."""
    messages = foxglove_module().messages
    stamp = messages.Timestamp(sec=time_ns // 1_000_000_000, nsec=time_ns % 1_000_000_000)
    groups: dict[str, dict[str, list[Any]]] = {}
    for marker in markers:
        group = groups.setdefault(marker.ns, {"cubes": [], "lines": [], "texts": []})
        if marker.kind in ("cube", "cube_list"):
            group["cubes"].extend(_cubes(messages, marker))
        elif marker.kind == "line_strip":
            points = [messages.Point3(x=p[0], y=p[1], z=p[2]) for p in marker.points]
            group["lines"].append(messages.LinePrimitive(type=messages.LinePrimitiveLineType.LineStrip,
                                                         thickness=marker.scale[0], points=points,
                                                         color=_colour(messages, marker.color)))  # fmt: skip
        elif marker.kind == "text":
            group["texts"].append(messages.TextPrimitive(pose=_pose(messages, marker.position), billboard=True,
                                                         font_size=marker.scale[2], text=marker.text,
                                                         color=_colour(messages, marker.color)))  # fmt: skip
    entities = [
        messages.SceneEntity(timestamp=stamp, frame_id=frame_id, id=ns, **parts) for ns, parts in groups.items()
    ]
    return messages.SceneUpdate(entities=entities)


def _listener() -> Any:
    """A ``foxglove`` server listener whose ``asked`` event is set by every new subscription (the loop then
    re-sends the last update, so a client that connects late sees the scene)."""
    from foxglove.websocket import ServerListener

    class Subscriptions(ServerListener):
        def __init__(self) -> None:
            self.asked = threading.Event()

        def on_subscribe(self, client: Any, channel: Any) -> None:
            self.asked.set()

    return Subscriptions()


@dataclass
class _Latest:
    scene: Any = None
    plan: dict[str, Any] | None = None


class Viewer:
    """The Foxglove channels of one view, served over WebSocket (``port`` 0: any free port) and, with
    ``mcap``, recorded to that file. ``show`` sends a new version; ``serve_pending`` re-sends it after a
    subscription; ``close`` stops the server and finishes the file."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, mcap: str | Path | None = None) -> None:
        foxglove = foxglove_module()
        self.context = foxglove.Context()
        self.scene = foxglove.channels.SceneUpdateChannel(SCENE_TOPIC, context=self.context)
        schema = foxglove.Schema(name=PLAN_FORMAT, encoding="jsonschema", data=b'{"type": "object"}')
        self.plan = foxglove.Channel(PLAN_TOPIC, schema=schema, message_encoding="json", context=self.context)
        self._listener = _listener()
        self._latest = _Latest()
        self._mcap = None
        if mcap is not None:
            try:
                self._mcap = foxglove.open_mcap(str(mcap), allow_overwrite=True, context=self.context)
            except Exception as error:
                raise BeliefSceneError(f"cannot write the MCAP file ({error})", mcap) from None
        try:
            self.server = foxglove.start_server(name="beliefscene", host=host, port=port, context=self.context,
                                                server_listener=self._listener)  # fmt: skip
        except Exception as error:
            self.close()
            raise BeliefSceneError(f"cannot serve on {host}:{port} ({error})") from None

    @property
    def port(self) -> int:
        return int(self.server.port)

    def show(self, markers: Sequence[Marker], plan: dict[str, Any] | None, frame_id: str = "map",
             time_ns: int | None = None) -> None:  # fmt: skip
        """Send one version: its scene update and, when given, its plan."""
        time_ns = time.time_ns() if time_ns is None else time_ns
        self._latest = _Latest(scene_update(markers, frame_id, time_ns), plan)
        self._send(time_ns)

    def _send(self, time_ns: int) -> None:
        self.scene.log(self._latest.scene, log_time=time_ns)
        if self._latest.plan is not None:
            self.plan.log(self._latest.plan, log_time=time_ns)

    def serve_pending(self) -> None:
        """Re-send the last version when a client subscribed since the last call (the MCAP file records it
        again too)."""
        if self._listener.asked.is_set() and self._latest.scene is not None:
            self._listener.asked.clear()
            self._send(time.time_ns())

    def close(self) -> None:
        server = getattr(self, "server", None)
        if server is not None:
            server.stop()
        if self._mcap is not None:
            self._mcap.close()
            self._mcap = None


def view_markers(
    completion: Completion, target: str | None, heatmap_class: str | None, predictor: Any
) -> tuple[list[Marker], dict[str, Any] | None]:
    """The markers and plan of one completion: the plan of ``target`` (None: no plan) and the heatmap of
    ``heatmap_class`` in every room (None: the plan's class, else each placed blind node's class)."""
    plan = None
    if target is not None:
        from beliefscene.navigation.search import plan_search, plan_to_dict

        plan = plan_to_dict(plan_search(completion.input, target, None, predictor=predictor))
    if heatmap_class is not None and heatmap_class not in completion.classes:
        raise BeliefSceneError(f"--class {heatmap_class!r} is not one of the model's {len(completion.classes)} classes")
    pairs = None if heatmap_class is None else [(i, heatmap_class) for i in range(len(completion.completed.rooms))]
    return scene_markers(completion, plan, pairs if pairs is not None else heatmap_classes(completion, plan)), plan


class _Stop:
    """SIGINT / SIGTERM set a flag the loop reads between steps."""

    def __init__(self) -> None:
        self.flag = threading.Event()
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _Stop:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.flag.set()

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def run_view(viewer: Viewer, completion: Completion, target: str | None, heatmap_class: str | None, predictor: Any,
             frame_id: str = "map", duration_s: float | None = None) -> int:  # fmt: skip
    """Show one completed scene until SIGINT/SIGTERM (or ``duration_s``), answering every new subscriber."""
    markers, plan = view_markers(completion, target, heatmap_class, predictor)
    viewer.show(markers, plan, frame_id)
    print(f"view: {len(markers)} markers on ws://127.0.0.1:{viewer.port} ({SCENE_TOPIC}); Ctrl-C stops",
          flush=True)  # fmt: skip
    end = None if duration_s is None else time.monotonic() + duration_s
    with _Stop() as stop:
        while not stop.flag.wait(POLL_S) and (end is None or time.monotonic() < end):
            viewer.serve_pending()
    return 0


def run_view_stream(viewer: Viewer, sub_url: str, target: str | None, heatmap_class: str | None, predictor: Any,
                    frame_id: str = "map", duration_s: float | None = None) -> int:  # fmt: skip
    """Complete and show every graph a ZMQ publisher at ``sub_url`` sends (newest first, as ``live``: a graph
    that does not decode or complete is one warning and skipped) until SIGINT/SIGTERM or ``duration_s``."""
    import zmq

    from beliefscene.pipeline.complete import complete_dsg
    from beliefscene.pipeline.live import decode_message

    context = zmq.Context()
    socket = context.socket(zmq.SUB)
    socket.setsockopt(zmq.SUBSCRIBE, b"")
    socket.setsockopt(zmq.LINGER, 0)
    try:
        socket.connect(sub_url)
    except zmq.ZMQError as error:
        socket.close()
        context.term()
        raise BeliefSceneError(f"cannot connect --sub {sub_url} ({error})") from None
    end = None if duration_s is None else time.monotonic() + duration_s
    versions = 0
    print(f"view: waiting for graphs on {sub_url}; ws://127.0.0.1:{viewer.port}; Ctrl-C stops", flush=True)
    try:
        with _Stop() as stop:
            while not stop.flag.is_set() and (end is None or time.monotonic() < end):
                viewer.serve_pending()
                if not socket.poll(int(POLL_S * 1000)):
                    continue
                message = socket.recv()
                while socket.poll(0):  # newest first
                    message = socket.recv()
                try:
                    _completed, completion = complete_dsg(decode_message(message, sub_url), predictor)
                    markers, plan = view_markers(completion, target, heatmap_class, predictor)
                except BeliefSceneError as error:
                    print(f"warning: {error}", file=sys.stderr, flush=True)
                    continue
                versions += 1
                viewer.show(markers, plan, frame_id)
                print(
                    f"version {versions}: {len(completion.completed.rooms)} rooms, {len(markers)} markers", flush=True
                )
    finally:
        socket.close()
        context.term()
    return 0
