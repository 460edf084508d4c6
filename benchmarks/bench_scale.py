"""The building search at scale: seconds and peak memory of ``plan_search`` on grids of 50 to 10 000 rooms.

A building of N rooms of 4 x 4 m on a square grid, boxes touching (so the connectivity is the touching-boxes
fallback: a guessed door on every shared wall), each room with two or three objects of everyday classes and
no room type; the target is a towel, from the first room, with the shipped model. Each size runs in a child
process of its own (``nice``, address space limited to ``--memory-gb``, one thread), which reports its
stages' seconds (and the CPU seconds of ``plan_search``: on a shared machine the better measure); the parent
reads the child's peak resident memory and CPU time from ``wait4``. The library is called, not the CLI:
scene files are refused above ``io.scene_json.MAX_ROOMS`` rooms. Prints one line per size and writes
``benchmarks/results/bench_scale.json`` (the sizes run are merged into it).

    python benchmarks/bench_scale.py [--sizes 50 200 1000] [--memory-gb 4]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from beliefscene.core.scene import SceneGraph

RESULTS = Path(__file__).resolve().parent / "results" / "bench_scale.json"
ROOM = 4.0  # metres
CLASSES = ("chair", "table", "sofa", "bed", "sink", "plant", "book", "lamp")


def grid_scene(count: int, seed: int = 0) -> SceneGraph:
    """A ``count``-room grid building (rooms r0, r1, ...; square grid, touching boxes)."""
    import numpy as np

    from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph

    rng = np.random.default_rng(seed)
    columns = math.ceil(math.sqrt(count))
    rooms = []
    for i in range(count):
        x, y = (i % columns) * ROOM, (i // columns) * ROOM
        objects = tuple(
            ObjectNode(f"o{i}_{k}", str(rng.choice(CLASSES)), (x + float(rng.uniform(0.5, 3.5)),
                       y + float(rng.uniform(0.5, 3.5)), 0.4))
            for k in range(int(rng.integers(2, 4)))
        )  # fmt: skip
        rooms.append(Room(f"r{i}", Bounds((x, y, 0.0), (x + ROOM, y + ROOM, 2.5)), objects=objects))
    return SceneGraph(f"grid{count}", tuple(rooms), source="bench")


def child(count: int) -> None:
    """Plan one search on a ``count``-room grid and print the stages' seconds as JSON."""
    began = time.perf_counter()
    from beliefscene.learning.inference import load_run
    from beliefscene.navigation.connectivity import connectivity_for
    from beliefscene.navigation.search import plan_search
    from beliefscene.navigation.travel import TravelModel

    stages = {"import": time.perf_counter() - began}
    t = time.perf_counter()
    scene = grid_scene(count)
    predictor = load_run(None)
    stages["scene and model"] = time.perf_counter() - t
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        connectivity = connectivity_for(scene)
        stages["connectivity"] = time.perf_counter() - t
        t = time.perf_counter()
        TravelModel(scene, connectivity)
        stages["travel model"] = time.perf_counter() - t
        t, cpu = time.perf_counter(), time.process_time()
        result = plan_search(scene, "towel", start="r0", predictor=predictor, connectivity=connectivity)
    stages["plan_search"] = time.perf_counter() - t
    stages["plan_search_cpu"] = time.process_time() - cpu
    plan = result.plan
    print(json.dumps({
        "rooms": count, "portals": len(connectivity.portals), "stages_s": {k: round(v, 3) for k, v in stages.items()},
        "total_s": round(time.perf_counter() - began, 3), "method": plan.method,
        "order_ms": round(plan.planning_ms, 1), "waypoints": len(plan.waypoints),
        "expected_distance_m": round(plan.expected_distance, 2), "unreachable": len(plan.unreachable),
    }))  # fmt: skip


def run(count: int, memory_gb: float) -> dict[str, object]:
    """One size in a child process: its report, peak RSS (MB) and wall seconds (or why it failed)."""
    limit = int(memory_gb * 2**30)

    def limits() -> None:
        os.nice(10)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        began = time.perf_counter()
        process = subprocess.Popen([sys.executable, __file__, "--child", str(count)], stdout=out, stderr=err,
                                   preexec_fn=limits, env={**os.environ, "OMP_NUM_THREADS": "1"})  # fmt: skip
        try:
            _pid, status, usage = os.wait4(process.pid, 0)
        except KeyboardInterrupt:
            process.kill()
            raise
        wall = time.perf_counter() - began
        out.seek(0), err.seek(0)
        lines = out.read().strip().splitlines()
        entry: dict[str, object] = json.loads(lines[-1]) if status == 0 and lines else {"rooms": count}
        if status != 0:
            entry["error"] = (err.read().strip().splitlines() or ["?"])[-1][:300]
    entry["wall_s"] = round(wall, 2)
    entry["cpu_s"] = round(usage.ru_utime + usage.ru_stime, 2)
    entry["peak_rss_mb"] = round(usage.ru_maxrss / 1024, 1)
    entry["memory_limit_gb"] = memory_gb
    return entry


def main() -> None:
    """Run the sizes and merge the results into the JSON file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[50, 200, 1000])
    parser.add_argument("--memory-gb", type=float, default=4.0)
    parser.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        child(args.child)
        return
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    report = json.loads(RESULTS.read_text()) if RESULTS.exists() else {"sizes": {}}
    for count in args.sizes:
        entry = run(count, args.memory_gb)
        report["sizes"][str(count)] = entry
        print(json.dumps(entry))
    report["machine"] = {"python": platform.python_version(), "cpu": platform.processor() or platform.machine(),
                         "cores": os.cpu_count(), "note": "shared machine; wall seconds include its load"}  # fmt: skip
    report["sizes"] = dict(sorted(report["sizes"].items(), key=lambda kv: int(kv[0])))
    RESULTS.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
