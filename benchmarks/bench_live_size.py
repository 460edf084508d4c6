"""How large a graph ``beliefscene live`` completes within 100 ms and within 1 s.

For buildings of 10 to 2 000 rooms (procedural houses and offices tiled side by side, 30 m apart, with their
furniture), times what live does with one message, in-process: ``pipeline.live.complete_message`` (the
depth check, decoding, the conversion, the proposals, the model, the placement, the predicted nodes) and
the re-encoding it publishes. One torch thread. Prints the median of ``--runs`` per size and the largest
size within each budget; writes ``benchmarks/results/live_size.json``.

    python benchmarks/bench_live_size.py [--runs 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from dataclasses import replace
from pathlib import Path

import torch

from beliefscene.core.files import atomic_write_text
from beliefscene.core.scene import Bounds, Room, SceneGraph
from beliefscene.io.dsg_writer import scene_to_dsg
from beliefscene.learning.inference import load_run
from beliefscene.pipeline.live import LiveState, complete_message
from beliefscene.procedural import generate_building

RESULTS = Path(__file__).resolve().parent / "results" / "live_size.json"
SIZES = (10, 25, 50, 100, 200, 500, 1000, 2000)
SPACING_M = 30.0
BUDGETS_MS = (100.0, 1000.0)


def _moved(room: Room, prefix: str, dx: float, dy: float) -> Room:
    def box(b: Bounds) -> Bounds:
        return Bounds((b.min[0] + dx, b.min[1] + dy, b.min[2]), (b.max[0] + dx, b.max[1] + dy, b.max[2]))

    objects = tuple(
        replace(o, id=prefix + o.id, position=(o.position[0] + dx, o.position[1] + dy, o.position[2]))
        for o in room.objects
    )
    return replace(room, id=prefix + room.id, bounds=box(room.bounds), objects=objects, polygon=None)


def tiled(rooms: int) -> SceneGraph:
    """A building of exactly ``rooms`` rooms: procedural buildings on a grid, the last one cut."""
    out: list[Room] = []
    seed = 0
    while len(out) < rooms:
        building = generate_building(seed, "house" if seed % 2 == 0 else "office")
        dx, dy = SPACING_M * (seed % 8), SPACING_M * (seed // 8)
        out.extend(_moved(r, f"b{seed}-", dx, dy) for r in building.rooms[: rooms - len(out)])
        seed += 1
    return SceneGraph(f"tiled-{rooms}", tuple(out), source="procedural")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    predictor = load_run(None)
    results = []
    for size in SIZES:
        scene = tiled(size)
        message = scene_to_dsg(scene)[0].to_binary()
        times = []
        for _ in range(args.runs + 1):  # the first one warms up
            began = time.perf_counter()
            outcome = complete_message(message, predictor, LiveState(), "bench")
            assert outcome is not None, "the benchmark graph was not completed"
            outcome.graph.to_binary()
            times.append((time.perf_counter() - began) * 1000.0)
        objects = sum(len(r.objects) for r in scene.rooms)
        entry = {"rooms": size, "objects": objects, "message_kb": round(len(message) / 1024, 1),
                 "median_ms": round(statistics.median(times[1:]), 1), "max_ms": round(max(times[1:]), 1)}  # fmt: skip
        results.append(entry)
        print(f"{size:5d} rooms, {objects:6d} objects ({entry['message_kb']} KB): median {entry['median_ms']} ms")
    within = {f"{int(b)}_ms": max((r["rooms"] for r in results if r["median_ms"] <= b), default=0) for b in BUDGETS_MS}
    report = {"machine": platform.processor() or platform.machine(), "torch_threads": 1, "runs": args.runs,
              "sizes": results, "largest_rooms_within": within}  # fmt: skip
    RESULTS.parent.mkdir(exist_ok=True)
    atomic_write_text(RESULTS, json.dumps(report, indent=1) + "\n")
    print(f"largest within 100 ms: {within['100_ms']} rooms; within 1 s: {within['1000_ms']} rooms; wrote {RESULTS}")


if __name__ == "__main__":
    main()
