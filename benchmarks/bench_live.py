"""Live latency of ``beliefscene live``: graph version received -> completed graph published.

Starts ``beliefscene live --threads 1`` (pinned to one core with ``taskset`` where available) on
127.0.0.1, sends versions of a 10- and a 50-room building with spark_dsg's DsgSender at 1, 5 and 20
versions per second, and reads the answers with spark_dsg's DsgReceiver. Reports, per building and
rate, p50 / p99 of live's own latency (its status lines: newest message arrived -> published) and
of the end-to-end latency seen by the client (sent -> answer decoded), the versions answered and
dropped as stale, live's CPU time per processed version (user + system, all its threads: what the
latency would be on a core of its own; on a shared core the latency is longer by the time others
ran) and live's resident memory before and after. Each version differs (a counter in the graph's
metadata), so none is answered from the cache.

    python benchmarks/bench_live.py                       # about 3 minutes
    python benchmarks/bench_live.py --versions 200 --slow-versions 200   # the issue's 200 at 1 Hz too
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from spark_dsg.zmq import DsgReceiver, DsgSender

from beliefscene.core.files import atomic_write_json
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.io.dsg_writer import scene_to_dsg

ROOT = Path(__file__).resolve().parents[1]
FURNITURE = [("bed", (1.6, 2.0, 0.6)), ("sofa", (2.0, 0.9, 0.8)), ("table", (1.0, 0.6, 0.75)),
             ("chair", (0.5, 0.5, 0.9)), ("refrigerator", (0.7, 0.7, 1.8)), ("desk", (1.2, 0.6, 0.75))]  # fmt: skip


def building(rooms: int, seed: int = 0) -> SceneGraph:
    """``rooms`` rooms of 4 m x 4 m on a grid, each with 2 to 4 pieces of furniture."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(rooms):
        x0, y0 = 4.0 * (i % 10), 4.0 * (i // 10)
        objects = []
        for j in range(int(rng.integers(2, 5))):
            label, size = FURNITURE[int(rng.integers(len(FURNITURE)))]
            x, y = x0 + float(rng.uniform(1, 3)), y0 + float(rng.uniform(1, 3))
            objects.append(ObjectNode(f"o{i}_{j}", label, (x, y, size[2] / 2), size))
        out.append(Room(f"r{i}", Bounds((x0, y0, 0.0), (x0 + 4, y0 + 4, 2.5)), objects=tuple(objects)))
    return SceneGraph(f"bench{rooms}", tuple(out))


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def cpu_seconds(pid: int) -> float:
    """User + system CPU time the process has used so far (``/proc/PID/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def percentiles(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"p50": None, "p99": None, "max": None}
    array = np.asarray(values)
    return {"p50": round(float(np.percentile(array, 50)), 2), "p99": round(float(np.percentile(array, 99)), 2),
            "max": round(float(array.max()), 2)}  # fmt: skip


def run_rate(graph: Any, rate: float, versions: int, sender: Any, receiver: Any) -> dict[str, Any]:
    sent: dict[int, float] = {}
    latencies: list[float] = []
    done = threading.Event()

    def receive() -> None:
        while not done.is_set():
            if receiver.recv(50):
                got = time.perf_counter()
                key = receiver.graph.metadata.get().get("bench_version")
                if key in sent:
                    latencies.append((got - sent[key]) * 1000)

    thread = threading.Thread(target=receive, daemon=True)
    thread.start()
    start = time.perf_counter()
    for k in range(versions):
        graph.metadata.add({"bench_version": k + int(rate * 1e6)})
        target = start + k / rate
        time.sleep(max(0.0, target - time.perf_counter()))
        sent[k + int(rate * 1e6)] = time.perf_counter()
        sender.send(graph)
    time.sleep(1.5)
    done.set()
    thread.join(timeout=2)
    return {"sent": versions, "answered": len(latencies), "end_to_end_ms": percentiles(latencies)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rooms", type=int, nargs="+", default=[10, 50])
    parser.add_argument("--rates", type=float, nargs="+", default=[1.0, 5.0, 20.0])
    parser.add_argument("--versions", type=int, default=200, help="versions per run at 5 and 20 Hz")
    parser.add_argument("--slow-versions", type=int, default=30, help="versions per run at rates under 5 Hz")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "live.json"))
    args = parser.parse_args()
    results: dict[str, Any] = {"machine": os.uname().machine, "cpus": os.cpu_count(), "runs": []}
    for rooms in args.rooms:
        sub_port, pub_port = free_port(), free_port()
        log = Path(f"/tmp/bench_live_{os.getpid()}_{rooms}.log")
        command = [sys.executable, "-m", "beliefscene.cli.main", "live", "--threads", "1",
                   "--sub", f"tcp://127.0.0.1:{sub_port}", "--pub", f"tcp://127.0.0.1:{pub_port}"]  # fmt: skip
        if shutil.which("taskset"):
            command = ["taskset", "-c", "0", *command]
        sender = DsgSender(f"tcp://127.0.0.1:{sub_port}")
        with log.open("w") as handle:
            process = subprocess.Popen(command, stdout=handle, stderr=subprocess.STDOUT, text=True)
        while "live: ready" not in log.read_text():
            if process.poll() is not None:
                raise SystemExit(log.read_text())
            time.sleep(0.2)
        receiver = DsgReceiver(f"tcp://127.0.0.1:{pub_port}")
        graph, _ = scene_to_dsg(building(rooms))
        time.sleep(0.5)  # let the subscriptions settle
        run_rate(graph, 5.0, 5, sender, receiver)  # warm-up, not reported
        for rate in args.rates:
            before_lines = len(log.read_text().splitlines())
            memory_before, cpu_before = rss_mb(process.pid), cpu_seconds(process.pid)
            versions = args.versions if rate >= 5 else args.slow_versions
            result = run_rate(graph, rate, versions, sender, receiver)
            cpu = cpu_seconds(process.pid) - cpu_before
            lines = log.read_text().splitlines()[before_lines:]
            own = [float(m.group(1)) for line in lines if (m := re.search(r"latency ([\d.]+) ms", line))]
            dropped = sum(int(m.group(1)) for line in lines if (m := re.search(r"dropped (\d+) stale", line)))
            cpu_ms = round(1000 * cpu / max(1, len(own)), 1)
            run = {"rooms": rooms, "rate_hz": rate, **result, "processed": len(own), "dropped_stale": dropped,
                   "live_latency_ms": percentiles(own), "live_cpu_ms_per_version": cpu_ms,
                   "rss_mb_before": round(memory_before, 1), "rss_mb_after": round(rss_mb(process.pid), 1)}  # fmt: skip
            results["runs"].append(run)
            print(json.dumps(run), flush=True)
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=20)
    atomic_write_json(args.out, results)
    print(f"results -> {args.out}")


if __name__ == "__main__":
    main()
