"""Live search: ``beliefscene live --target towel --plan-pub URL --requests URL`` as a real process on 127.0.0.1.

1. **Latency**: a 50-room building (``bench_live.building``) sent with spark_dsg's DsgSender at 5 Hz, the robot
   walking through it (a new AGENTS-layer node per version, 0.5 m on, timestamp k s, as Hydra's agent layer
   grows); each plan read on ``--plan-pub`` is matched to the version sent by its ``live.agent_time_ns``.
   Reported per version: plan received - graph sent (p50 / p99 / max), the versions sent that got no plan
   (skipped as stale by the planning thread), the versions completed by the loop (it lags: completion takes
   longer than planning) and dropped as stale, live's CPU time per completed version (user + system, all its
   threads), the planning thread's own CPU time per planned version (``status``: the latency on a core of
   its own, were it not sharing Python's GIL with the completion) and the plans' ``live.latency_ms``.
2. **Target change**: halfway, ``set_target plant`` on ``--requests``; every plan of a version before the one
   the reply names must be the towel's, every one from it the plant's; reported: the plans checked and the
   seconds from the request to the first plant plan.
3. **Fuzz**: thousands of hostile requests (random bytes, random JSON shapes, known commands with wrong types,
   deep nesting, over-long text, several frames, invalid UTF-8, messages over ``--max-message-bytes``, raw
   TCP garbage) while the graphs keep coming at 1 Hz; counted: replies (ok / error), requests left
   unanswered (only those over ``--max-message-bytes`` may be: ZMQ drops their sender), and deaths (live
   exited). Afterwards ``set_target towel`` and a plan must still arrive. Labels the fuzz sets are read by
   live's loop (the embedding model, seconds each): live runs with a cache folder of its own.

    python benchmarks/bench_live_search.py                   # about 2 minutes
    python benchmarks/bench_live_search.py --cpus 0          # live pinned to one core, as bench_live.py
    python benchmarks/bench_live_search.py --versions 300 --fuzz 5000
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import spark_dsg
import zmq
from spark_dsg.zmq import DsgSender

from beliefscene.core.files import atomic_write_json
from beliefscene.io.dsg_writer import scene_to_dsg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_live import building, cpu_seconds, free_port, percentiles, rss_mb

ROOT = Path(__file__).resolve().parents[1]
MAX_MESSAGE_BYTES = 4 << 20
"""live's ``--max-message-bytes`` here (the 50-room graph is far smaller)."""
REPLY_TIMEOUT_MS = 5000
COMMANDS = ["status", "set_target", "clear_target", "set_position"]


def children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Linux ``/proc``; the planning process and multiprocessing's helper)."""
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(c) for c in path.read_text().split()] if path.is_file() else []


def walk(k: int) -> tuple[float, float, float]:
    """The robot's k-th position: 0.5 m per version along the rows of rooms (y = 2, 6, ...), back and forth."""
    row, along = divmod(k * 0.5, 36.0)
    x = 2.0 + along if int(row) % 2 == 0 else 38.0 - along
    return (x, 2.0 + 4.0 * (int(row) % 5), 0.0)


def add_pose(graph: Any, k: int) -> None:
    agent = spark_dsg.AgentNodeAttributes()
    agent.position = np.array(walk(k))
    agent.timestamp = datetime.timedelta(seconds=k)
    graph.add_node(graph.get_layer_key(spark_dsg.DsgLayers.AGENTS).layer, spark_dsg.NodeSymbol("a", k), agent, ord("a"))


class Plans:
    """A thread reading live's plans: ``(received perf_counter s, plan)`` per plan."""

    def __init__(self, context: Any, url: str) -> None:
        self.socket = context.socket(zmq.SUB)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt_string(zmq.SUBSCRIBE, "")
        self.socket.connect(url)
        self.got: list[tuple[float, dict[str, Any]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            if self.socket.poll(50):
                message = self.socket.recv()
                self.got.append((time.perf_counter(), json.loads(message)))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.socket.close(linger=0)


def request(context: Any, url: str, frames: list[bytes], holder: dict[str, Any]) -> dict[str, Any] | None:
    """Send one request on the REQ socket in ``holder`` (a fresh one when the last got no reply); the reply,
    or None after ``REPLY_TIMEOUT_MS``."""
    if holder.get("socket") is None:
        req = context.socket(zmq.REQ)
        req.setsockopt(zmq.LINGER, 0)
        req.connect(url)
        holder["socket"] = req
    req = holder["socket"]
    req.send_multipart(frames)
    if not req.poll(REPLY_TIMEOUT_MS):
        req.close(linger=0)
        holder["socket"] = None
        return None
    return dict(json.loads(req.recv()))


def random_json(rng: random.Random, depth: int = 0) -> Any:
    kind = rng.randrange(8 if depth < 4 else 5)
    if kind == 0:
        return None
    if kind == 1:
        return rng.choice([True, False])
    if kind == 2:
        return rng.choice([0, -1, 10**30, 1e308, -1e-308, 3.5, rng.uniform(-1e6, 1e6)])
    if kind == 3:
        return "".join(chr(rng.randrange(1, 0x3000)) for _ in range(rng.randrange(0, 30)))
    if kind == 4:
        return rng.choice([*COMMANDS, "", "STATUS", "set_target ", "\u0000", "rm -rf /"])
    if kind in (5, 6):
        return [random_json(rng, depth + 1) for _ in range(rng.randrange(0, 4))]
    return {rng.choice(["command", "target", "position", "x", ""]): random_json(rng, depth + 1)
            for _ in range(rng.randrange(0, 4))}  # fmt: skip


def hostile(rng: random.Random) -> tuple[list[bytes], bool]:
    """One hostile request: its frames, and whether it is over ``--max-message-bytes`` (no reply expected)."""
    kind = rng.randrange(12)
    if kind == 0:
        return [bytes(rng.randrange(256) for _ in range(rng.randrange(0, 3000)))], False
    if kind == 1:
        return [json.dumps(random_json(rng)).encode()], False
    if kind == 2:
        command = rng.choice(COMMANDS)
        extra = {rng.choice(["target", "position", "command", "junk"]): random_json(rng)}
        return [json.dumps({"command": command, **extra}).encode()], False
    if kind == 3:
        return [b"[" * rng.randrange(1, 200_000)], False
    if kind == 4:
        return [json.dumps({"command": "set_target", "target": "x" * rng.randrange(150, 100_000)}).encode()], False
    if kind == 5:
        return [b'{"command": "status"}', *(b"frame" for _ in range(rng.randrange(1, 5)))], False
    if kind == 6:
        return [b'{"command": "set_target", "target": "\xff\xfe\x80"}'], False
    if kind == 7:
        return [json.dumps({"command": "set_position", "position": random_json(rng)}).encode()], False
    if kind == 8:
        text = rng.choice(['{"command": "set_position", "position": [NaN, 1, 2]}', '{"command": Infinity}',
                           '{"command": "status"', '{"command": "status"}}', '\ufeff{"command": "status"}',
                           '{"command": "status", "command": "launch"}', "1" * 10_000])  # fmt: skip
        return [text.encode()], False
    if kind == 9 and rng.random() < 0.01:
        return [b"\x00" * (MAX_MESSAGE_BYTES + 1)], True
    if kind == 10:
        return [b""], False
    return [bytes(rng.randrange(256) for _ in range(rng.randrange(60_000, 70_000)))], False


def raw_garbage(port: int, rng: random.Random) -> None:
    """A plain TCP connection that sends random bytes (no ZMTP greeting) and closes."""
    with socket.create_connection(("127.0.0.1", port), timeout=2) as raw:
        raw.sendall(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 4096))))


def send_versions(graph: Any, sender: Any, rate: float, first: int, count: int, sent: dict[int, float],
                  during: Any = None) -> None:  # fmt: skip
    """Send versions ``first .. first + count - 1`` at ``rate`` Hz, each with the robot's next pose; ``during``
    (called with the version number before each send) may act on the side."""
    start = time.perf_counter()
    for i in range(count):
        k = first + i
        add_pose(graph, k)
        time.sleep(max(0.0, start + i / rate - time.perf_counter()))
        if during is not None:
            during(k)
        sent[k] = time.perf_counter()
        sender.send(graph)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rooms", type=int, default=50)
    parser.add_argument("--rate", type=float, default=5.0)
    parser.add_argument("--versions", type=int, default=200)
    parser.add_argument("--fuzz", type=int, default=3000, help="hostile requests")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cpus", default=None, help="pin live to these CPUs (taskset -c), e.g. 0")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "live_search.json"))
    args = parser.parse_args()
    rng = random.Random(args.seed)
    ports = {name: free_port() for name in ("sub", "pub", "plan", "requests")}
    url = {name: f"tcp://127.0.0.1:{port}" for name, port in ports.items()}
    log = Path(f"/tmp/bench_live_search_{os.getpid()}.log")
    command = [sys.executable, "-m", "beliefscene.cli.main", "live", "--threads", "1", "--target", "towel",
               "--sub", url["sub"], "--pub", url["pub"], "--plan-pub", url["plan"], "--requests", url["requests"],
               "--max-message-bytes", str(MAX_MESSAGE_BYTES)]  # fmt: skip
    if args.cpus and shutil.which("taskset"):
        command = ["taskset", "-c", args.cpus, *command]
    context = zmq.Context()
    sender = DsgSender(url["sub"])
    env = {**os.environ, "XDG_CACHE_HOME": tempfile.mkdtemp(prefix="bench_live_search_cache_")}
    with log.open("w") as handle:
        process = subprocess.Popen(command, stdout=handle, stderr=subprocess.STDOUT, text=True, env=env)
    while "live: ready" not in log.read_text():
        if process.poll() is not None:
            raise SystemExit(log.read_text())
        time.sleep(0.2)
    plans = Plans(context, url["plan"])
    graph, _ = scene_to_dsg(building(args.rooms))
    sent: dict[int, float] = {}
    time.sleep(0.5)  # let the subscriptions settle
    send_versions(graph, sender, args.rate, 0, 10, sent)  # warm-up, not reported
    time.sleep(1.0)
    results: dict[str, Any] = {"machine": os.uname().machine, "cpus": os.cpu_count(), "pinned_to": args.cpus,
                               "load_average_before": os.getloadavg()[0], "rooms": args.rooms,
                               "rate_hz": args.rate}  # fmt: skip

    # 1 and 2: latency, with a target change halfway
    first, change_at = 10, 10 + args.versions // 2
    holder: dict[str, Any] = {}
    change: dict[str, Any] = {}

    def change_target(k: int) -> None:
        if k == change_at:
            change["at"] = time.perf_counter()
            change["reply"] = request(context, url["requests"], [b'{"command": "set_target", "target": "plant"}'],
                                      holder)  # fmt: skip

    status_before = request(context, url["requests"], [b'{"command": "status"}'], holder) or {}
    received_before = len(plans.got)
    lines_before = len(log.read_text().splitlines())
    cpu_before, memory_before = cpu_seconds(process.pid), rss_mb(process.pid)
    send_versions(graph, sender, args.rate, first, args.versions, sent, change_target)
    time.sleep(1.5)
    cpu = cpu_seconds(process.pid) - cpu_before
    status_after = request(context, url["requests"], [b'{"command": "status"}'], holder) or {}
    planned = status_after.get("planned_version", 0) - status_before.get("planned_version", 0)
    planning_cpu = status_after.get("planning_cpu_s", 0.0) - status_before.get("planning_cpu_s", 0.0)
    lines = log.read_text().splitlines()[lines_before:]
    processed = sum(1 for line in lines if re.match(r"version \d+:", line))
    dropped = sum(int(m.group(1)) for line in lines if (m := re.search(r"dropped (\d+) stale", line)))
    got = plans.got[received_before:]
    latencies = []
    for at, plan in got:
        k = plan["live"]["agent_time_ns"] // 1_000_000_000
        if k in sent and k >= first:
            latencies.append((at - sent[k]) * 1000)
    reply = change.get("reply") or {}
    applies = reply.get("applies_from_version")
    wrong = [p["live"]["version"] for _, p in got
             if applies is not None and (p["target"] == "plant") != (p["live"]["version"] >= applies)]  # fmt: skip
    changed = [at for at, p in got if p["target"] == "plant"]
    results["latency"] = {
        "versions_sent": args.versions,
        "plans_received": len(latencies),
        "versions_without_a_plan": args.versions - len(latencies),
        "versions_completed": processed,
        "completion_dropped_stale": dropped,
        "plan_received_minus_graph_sent_ms": percentiles(latencies),
        "own_latency_ms": percentiles([p["live"]["latency_ms"] for _, p in got]),
        "planning_thread_cpu_ms_per_version": round(1000 * planning_cpu / max(1, planned), 1),
        "live_cpu_ms_per_completed_version": round(1000 * cpu / max(1, processed), 1),
        "rss_mb_before": round(memory_before, 1),
        "rss_mb_after": round(rss_mb(process.pid), 1),
        "planning_process_rss_mb": [round(rss_mb(child), 1) for child in children(process.pid)],
    }
    results["target_change"] = {
        "reply_ok": bool(reply.get("ok")),
        "applies_from_version": applies,
        "plans_checked": len(got),
        "plans_with_the_wrong_target": len(wrong),
        "seconds_to_first_plant_plan": round(changed[0] - change["at"], 3) if changed and "at" in change else None,
    }
    print(json.dumps({"latency": results["latency"], "target_change": results["target_change"]}), flush=True)

    # 3: fuzz, graphs at 1 Hz meanwhile
    stop_graphs = threading.Event()

    def graphs_meanwhile() -> None:
        k = first + args.versions
        while not stop_graphs.is_set():
            send_versions(graph, sender, 1.0, k, 1, sent)
            k += 1
            stop_graphs.wait(1.0)

    feeder = threading.Thread(target=graphs_meanwhile, daemon=True)
    feeder.start()
    counts = {"requests": 0, "ok": 0, "error": 0, "unanswered": 0, "unanswered_oversized": 0, "raw_tcp": 0}
    began = time.perf_counter()
    holder = {}
    for i in range(args.fuzz):
        if i % 50 == 0:
            raw_garbage(ports["requests"], rng)
            counts["raw_tcp"] += 1
        frames, oversized = hostile(rng)
        answer = request(context, url["requests"], frames, holder)
        counts["requests"] += 1
        if answer is None:
            counts["unanswered_oversized" if oversized else "unanswered"] += 1
        else:
            counts["ok" if answer.get("ok") else "error"] += 1
        if process.poll() is not None:
            break
    fuzz_s = time.perf_counter() - began
    stop_graphs.set()
    feeder.join(timeout=5)
    after = request(context, url["requests"], [b'{"command": "set_target", "target": "towel"}'], holder)
    received = len(plans.got)
    deadline = time.monotonic() + 60
    k = max(sent) + 1
    while time.monotonic() < deadline and not any(p["target"] == "towel" for _, p in plans.got[received:]):
        send_versions(graph, sender, 2.0, k, 1, sent)
        k += 1
        time.sleep(0.5)
    results["fuzz"] = {
        **counts,
        "seconds": round(fuzz_s, 1),
        "deaths": int(process.poll() is not None),
        "set_target_after_ok": bool(after and after.get("ok")),
        "plan_after": any(p["target"] == "towel" for _, p in plans.got[received:]),
    }
    print(json.dumps({"fuzz": results["fuzz"]}), flush=True)
    plans.stop()
    if holder.get("socket") is not None:
        holder["socket"].close(linger=0)
    process.send_signal(signal.SIGTERM)
    results["exit_code"] = process.wait(timeout=20)
    text = log.read_text()
    results["tracebacks"] = text.count("Traceback")
    results["warnings"] = sorted({line for line in text.splitlines() if line.startswith("warning:")})[:20]
    results["load_average_after"] = os.getloadavg()[0]
    sender._socket.close(linger=0)
    context.destroy(linger=0)
    atomic_write_json(args.out, results)
    print(f"results -> {args.out}")


if __name__ == "__main__":
    main()
