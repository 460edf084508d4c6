"""A flood into ``beliefscene live``: is the last message completed soon after, and does memory stay flat?

Starts ``beliefscene live --threads 1`` on 127.0.0.1, sends a 10-room graph at ``--rate`` messages per
second for ``--seconds`` with spark_dsg's ``DsgSender`` (each message different), samples live's resident
memory (``/proc/PID/status``) every 0.25 s, and waits for the completed graph of the last message sent.
Prints and writes (``benchmarks/results/live_flood.json``) the messages sent, the seconds from the flood's
end to the last message's completed graph, and the memory at the start, its maximum and at the end.

    python benchmarks/bench_live_flood.py [--rate 1000] [--seconds 10]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from spark_dsg.zmq import DsgReceiver, DsgSender

from beliefscene.core.files import atomic_write_text
from beliefscene.io.dsg_writer import scene_to_dsg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_live_size import tiled

RESULTS = Path(__file__).resolve().parent / "results" / "live_flood.json"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    sub, pub = _free_port(), _free_port()
    log = Path(tempfile.mkdtemp(prefix="beliefscene-flood-")) / "live.log"
    command = [sys.executable, "-m", "beliefscene.cli.main", "live", "--sub", f"tcp://127.0.0.1:{sub}",
               "--pub", f"tcp://127.0.0.1:{pub}", "--threads", "1"]  # fmt: skip
    with log.open("w") as out:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        live = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=env)
    sender, receiver = DsgSender(f"tcp://127.0.0.1:{sub}"), DsgReceiver(f"tcp://127.0.0.1:{pub}")
    graph = scene_to_dsg(tiled(10))[0]
    samples: list[float] = []
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            samples.append(_rss_mb(live.pid))
            time.sleep(0.25)

    try:
        while not receiver.recv(200):  # until live answers: model loaded, sockets connected
            sender.send(graph)
        threading.Thread(target=sample, daemon=True).start()
        count = int(args.rate * args.seconds)
        began = time.perf_counter()
        for k in range(count):
            graph.metadata.add({"flood": k})
            time.sleep(max(0.0, began + k / args.rate - time.perf_counter()))
            sender.send(graph)
        ended = time.perf_counter()
        waited = None
        while time.perf_counter() < ended + 30.0:
            if receiver.recv(50) and receiver.graph.metadata.get().get("flood") == count - 1:
                waited = time.perf_counter() - ended
                break
        stop.set()
    finally:
        live.terminate()
        live.wait(30)
    report = {"rate_hz": args.rate, "seconds": args.seconds, "sent": count,
              "send_seconds": round(ended - began, 2),
              "last_completed_after_s": None if waited is None else round(waited, 3),
              "rss_mb": {"start": round(samples[0], 1), "max": round(max(samples), 1), "end": round(samples[-1], 1)},
              "live_exit_line": log.read_text().strip().splitlines()[-1]}  # fmt: skip
    RESULTS.parent.mkdir(exist_ok=True)
    atomic_write_text(RESULTS, json.dumps(report, indent=1) + "\n")
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
