"""``beliefscene live --target``'s planner in a process of its own (``SearchProcess``), beside the completion.

The completion holds Python's GIL for most of its 0.3-0.8 s per 50-room version, so a planning thread beside
it plans at about half speed (``docs/results.md``, live search); a process plans at full speed on another
core. The process runs a ``pipeline.live_search.LiveSearch`` with sockets of its own and sends each planned
version's plan back through a pipe, for the completed graphs' metadata.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import warnings
from typing import Any

from beliefscene.core.errors import BeliefSceneError
from beliefscene.pipeline.live import POLL_MS, LiveOptions, LiveState
from beliefscene.pipeline.live_search import LiveSearch, Plans, SearchOptions

START_TIMEOUT_S = 600.0
"""How long ``SearchProcess.open`` waits for the planning process to load the model and bind its sockets."""


def _planning_process(options: SearchOptions, live: LiveOptions, run: str | None, threads: int | None,
                      conn: Any) -> None:  # fmt: skip
    """The planning process (``SearchProcess``): load the model, open a ``LiveSearch`` on a context of its own,
    send each planned version's digest and plan to ``conn`` until it says stop or closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole process group: live stops it
    import zmq

    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.live import curve_authenticator

    if threads:
        import torch

        torch.set_num_threads(threads)
    context = zmq.Context()
    authenticator = None
    search: LiveSearch | None = None
    try:
        predictor = load_run(run)
        search = LiveSearch(options, predictor)
        search.warm_up()
        state = search.state  # the planner's warnings as live prints its own (no other thread here warns)
        warnings.showwarning = lambda message, *_: state.warn(str(message))
        if live.curve_keys is not None:
            authenticator = curve_authenticator(context, live.curve_keys)
        search.on_plan = lambda digest, plan: conn.send(("plan", digest, plan))
        search.open(LiveState(), context, live)
    except BeliefSceneError as error:
        conn.send(("error", str(error), None))
        return
    conn.send(("ready", None, None))
    try:
        while conn.recv() != "stop":
            pass
    except EOFError:  # live is gone
        pass
    finally:
        search.close()
        if authenticator is not None:
            authenticator.stop()
        context.destroy(linger=0)


class SearchProcess:
    """``LiveSearch`` in a process of its own, for ``beliefscene live``: the completion holds Python's lock (the
    GIL) for most of its 0.3-0.8 s per 50-room version, so a planning thread beside it runs at about half speed;
    a process plans at full speed on another core. Its plans come back through a pipe for ``annotate``. A
    planning process that dies is started again (a warning; the walked path starts afresh)."""

    def __init__(self, options: SearchOptions, run: str | None = None, threads: int | None = None) -> None:
        self.options, self._run, self._threads = options, run, threads
        self.plans = Plans()
        self._process: Any = None
        self._conn: Any = None
        self._reader: threading.Thread | None = None
        self._stopping = threading.Event()
        self._state: LiveState | None = None
        self._live: LiveOptions | None = None

    def open(self, state: LiveState, context: Any, live: LiveOptions) -> None:
        """Start the planning process (it binds ``--plan-pub`` and ``--requests`` and subscribes to ``--sub``) and
        wait until it is ready; its error, if it fails, as a ``BeliefSceneError``. ``context`` is not used."""
        self._state, self._live = state, live
        self._start()
        self._reader = threading.Thread(target=self._read, name="live-search-plans", daemon=True)
        self._reader.start()

    def _start(self) -> None:
        import multiprocessing

        assert self._live is not None
        spawn = multiprocessing.get_context("spawn")
        parent, child = spawn.Pipe()
        self._process = spawn.Process(target=_planning_process, name="beliefscene-live-search", daemon=True,
                                      args=(self.options, self._live, self._run, self._threads, child))  # fmt: skip
        self._process.start()
        child.close()
        if not parent.poll(START_TIMEOUT_S):
            self._process.kill()
            raise BeliefSceneError(f"the planning process did not start within {START_TIMEOUT_S:.0f} s")
        try:
            kind, detail, _ = parent.recv()
        except EOFError:
            raise BeliefSceneError(f"the planning process stopped (exit code {self._process.exitcode})") from None
        if kind == "error":
            self._process.join()
            raise BeliefSceneError(str(detail))
        self._conn = parent

    def _read(self) -> None:
        """Keep the plans the planning process sends; start it again when it dies."""
        while not self._stopping.is_set():
            try:
                if self._conn.poll(POLL_MS / 1000):
                    _, digest, plan = self._conn.recv()
                    self.plans.put(digest, plan)
            except (EOFError, OSError):
                if self._stopping.is_set():
                    return
                self._process.join(timeout=5)
                assert self._state is not None
                self._state.warn(f"the planning process stopped (exit code {self._process.exitcode}); started again")
                try:
                    self._start()
                except BeliefSceneError as error:
                    self._state.warn(f"no more plans: {error}")
                    return

    def annotate(self, graph: Any, message: bytes) -> str:
        """``Plans.annotate`` with the planning process's plans."""
        return self.plans.annotate(graph, message)

    def close(self) -> None:
        """Stop the planning process (it closes its sockets) and the reading thread."""
        self._stopping.set()
        if self._reader is not None:
            self._reader.join()
        if self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.send("stop")
        if self._process is not None:
            self._process.join(timeout=10)
            if self._process.is_alive():
                self._process.kill()
                self._process.join()
