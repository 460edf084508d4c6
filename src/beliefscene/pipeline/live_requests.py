"""The request socket of ``beliefscene live --requests URL``: JSON requests from ZMQ REQ clients, one reply each.

``answer`` checks and applies one request to the ``Control`` that the planner reads at each version;
``Requests`` serves the socket in a thread of its own. The protocol: ``docs/usage.md`` (live search) and
``pipeline.live_search``.
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.limits import MAX_LABEL_CHARS, text_problem
from beliefscene.core.scene import Vec3
from beliefscene.io.dsg_guard import check_json_depth
from beliefscene.pipeline.live import POLL_MS

MAX_REQUEST_BYTES = 64 << 10
"""Longest request read (bytes); a longer one gets an error reply unread. ZMQ itself refuses messages over
``--max-message-bytes`` (``ZMQ_MAXMSGSIZE``) by dropping the sender, as for ``--sub``."""
COMMANDS = ("clear_target", "set_position", "set_target", "status")
"""What the request socket answers."""


@dataclass
class Control:
    """What the request thread and the loop share (under ``lock``): the target and the position asked for,
    the last version whose planning began, and what ``status`` reports."""

    target: str | None = None
    position: Vec3 | None = None
    planned: int = 0
    """The last version whose planning began (a target change applies from the next one)."""
    target_error: str | None = None
    """Why the last target was dropped (a label nothing reads), or None."""
    last_plan: dict[str, Any] | None = None
    """A summary of the last plan published (``_summary``)."""
    walked: int = 0
    requests: int = 0
    refused: int = 0
    planning_cpu_s: float = 0.0
    """CPU time the planning thread has used (s)."""
    lock: threading.Lock = field(default_factory=threading.Lock)

    def take(self, version: int) -> tuple[str | None, Vec3 | None]:
        """The target and requested position for ``version``, whose planning begins now."""
        with self.lock:
            self.planned = version
            return self.target, self.position

    def status(self) -> dict[str, Any]:
        """What a ``status`` request is answered."""
        with self.lock:
            return {
                "target": self.target,
                "target_error": self.target_error,
                "position": None if self.position is None else list(self.position),
                "planned_version": self.planned,
                "walked_positions": self.walked,
                "last_plan": self.last_plan,
                "requests": self.requests,
                "refused": self.refused,
                "planning_cpu_s": round(self.planning_cpu_s, 3),
            }


def _position(value: Any) -> Vec3 | None:
    """A request's ``position``: three finite numbers (metres), or None; ``ValueError`` saying why otherwise."""
    if value is None:
        return None
    numbers = isinstance(value, list) and len(value) == 3 and all(type(v) in (int, float) for v in value)
    if not numbers or not all(math.isfinite(v) for v in value):
        raise ValueError(f"position is [x, y, z], three finite numbers in metres, or null; not {_shown(value)}")
    return (float(value[0]), float(value[1]), float(value[2]))


def _target(value: Any) -> str:
    """A request's ``target``: a label (text with a letter, at most ``MAX_LABEL_CHARS``); ``ValueError`` else."""
    if not isinstance(value, str):
        raise ValueError(f"target is a label (a string), not {_shown(value)}")
    if problem := text_problem(value, MAX_LABEL_CHARS):
        raise ValueError(f"target {problem}")
    if not any(ch.isalpha() for ch in value):
        raise ValueError(f"target {_shown(value)} is not a word")
    return value.strip()


def _shown(value: Any) -> str:
    """A value of a request as an error shows it: its JSON, cut to 40 characters."""
    text = json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


KEYS = {"status": set(), "clear_target": set(), "set_target": {"target"}, "set_position": {"position"}}
"""The keys each command takes besides ``command`` (all required)."""


def _request(frames: list[bytes]) -> dict[str, Any]:
    """One request, checked: a JSON object with a known ``command`` and its keys; ``ValueError`` saying why."""
    if len(frames) != 1:
        raise ValueError(f"a request is one frame, not {len(frames)}")
    data = frames[0]
    if len(data) > MAX_REQUEST_BYTES:
        raise ValueError(f"a request of {len(data)} bytes: more than the limit of {MAX_REQUEST_BYTES}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError("not UTF-8 text") from None
    try:
        check_json_depth(data)
        request = json.loads(text)
    except (BeliefSceneError, ValueError, RecursionError) as error:
        raise ValueError(f"not JSON ({str(error)[:80]})") from None
    if not isinstance(request, dict):
        raise ValueError(f'expected a JSON object such as {{"command": "status"}}, not {_shown(request)}')
    command = request.get("command")
    if not isinstance(command, str) or command not in KEYS:
        raise ValueError(f"unknown command {_shown(command)} (commands: {', '.join(COMMANDS)})")
    given = set(request) - {"command"}
    if missing := sorted(KEYS[command] - given):
        raise ValueError(f"{command} needs {', '.join(missing)}")
    if extra := sorted(given - KEYS[command]):
        raise ValueError(f"{command} takes no {_shown(extra[0])}")
    return request


def answer(frames: list[bytes], control: Control, source: str = "request socket") -> dict[str, Any]:
    """The reply to one request (``frames``: its ZMQ frames); applies it to ``control``. Never raises: anything
    wrong is an ``{"ok": false, "error": ...}`` reply in the project's error style (``source (request): ...``)."""
    try:
        request = _request(frames)
        command = request["command"]
        if command == "set_target":
            target = _target(request["target"])
        elif command == "set_position":
            position = _position(request["position"])
    except (ValueError, TypeError) as error:
        with control.lock:
            control.requests += 1
            control.refused += 1
        return {"ok": False, "error": str(BeliefSceneError(str(error), source, "request"))}
    with control.lock:
        control.requests += 1
        if command == "set_target":
            control.target, control.target_error = target, None
        elif command == "clear_target":
            control.target, control.target_error = None, None
        elif command == "set_position":
            control.position = position
        applies = control.planned + 1
    reply: dict[str, Any] = {"ok": True, "command": command}
    if command != "status":
        reply["applies_from_version"] = applies
    return {**reply, **control.status()}


class Requests:
    """The request socket of ``--requests``, answered by a thread (``answer``): one reply per request of a REQ
    client, always. It is a ROUTER socket that speaks REP's envelope (the routing frames up to the empty one
    come back before the reply) rather than a REP socket, whose state machine a peer that is not a ZMQ client
    (raw bytes taken for a ZMTP 1.0 message) can leave answering the wrong peer; a message without the
    envelope comes from no REQ client, nothing waits for its answer and it is dropped (counted as refused). A
    socket error closes the socket and binds a new one (retried until it binds or ``stop``)."""

    def __init__(self, bind: Callable[[], Any], control: Control, source: str) -> None:
        self._bind, self._control, self._source = bind, control, source
        self._socket = bind()
        self._stop = threading.Event()
        self._problems: list[str] = []
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._serve, name="live-requests", daemon=True)

    def _serve(self) -> None:
        import zmq

        while not self._stop.is_set():
            try:
                if self._socket.poll(POLL_MS, zmq.POLLIN):
                    self._answer(self._socket.recv_multipart(zmq.NOBLOCK))
            except zmq.Again:  # readable, then nothing: ZMQ dropped a malformed message
                continue
            except zmq.ZMQError as error:
                self._rebind(f"a socket error ({error})")

    def _answer(self, frames: list[bytes]) -> None:
        """Answer one message of the ROUTER socket: ``[peer, envelope..., b"", request frames...]``."""
        try:
            bottom = frames.index(b"", 1)
        except ValueError:
            with self._control.lock:
                self._control.requests += 1
                self._control.refused += 1
            return
        reply = answer(frames[bottom + 1 :], self._control, self._source)
        self._socket.send_multipart([*frames[: bottom + 1], json.dumps(reply).encode("utf-8")])

    def _rebind(self, why: str) -> None:
        import zmq

        self._socket.close(linger=0)
        with self._lock:
            self._problems.append(why)
        while not self._stop.is_set():
            try:
                self._socket = self._bind()
                return
            except (BeliefSceneError, zmq.ZMQError):
                self._stop.wait(POLL_MS / 1000)

    def start(self) -> None:
        self._thread.start()

    def problems(self) -> list[str]:
        """Why the socket was bound again since the last call."""
        with self._lock:
            problems, self._problems = self._problems, []
        return problems

    def stop(self) -> None:
        """Stop the thread (within ``POLL_MS``) and close the socket."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        self._socket.close(linger=0)
