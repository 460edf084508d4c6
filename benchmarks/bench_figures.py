"""Time the per-room figures of ``predict --figures`` (issue 21: goal at most 0.5 s a room).

Scenes: building 0 of the demo's embedded procedural data (``cli.demo.example_building``), the field-test
example, and the Stanford 3D Scene Graph building Benevolence when ``../shared/data/gibson3dsg`` holds it.
Each scene is completed once with the shipped model (not timed); then the per-room composition figures are
drawn as ``pipeline.complete.write_figures`` draws them (same calls, same file names), once to warm up and
``--repeats`` more times; seconds per room is the median over the repeats, wall-clock and CPU (on a shared
machine the CPU seconds change less with the other jobs; the load average is stored). The floor plan is
timed the same way. Writes ``benchmarks/results/bench_figures.json`` atomically; ``--baseline`` stores the run as the
baseline, a plain run keeps the stored baseline beside its own numbers.

    python benchmarks/bench_figures.py [--repeats 5] [--keep DIR] [--baseline]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.cli.demo import example_building
from beliefscene.core.completion import Completion
from beliefscene.core.files import atomic_write_json, read_json
from beliefscene.figures.layout import plot_completed_floorplan, plot_room_composition
from beliefscene.io.gibson import load_gibson
from beliefscene.io.scene_json import load_scene
from beliefscene.pipeline.complete import complete_scene, figure_names

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "bench_figures.json"
BENEVOLENCE = ROOT.parent / "shared" / "data" / "gibson3dsg" / "3DSceneGraph_Benevolence.npz"
FIELD_TEST = ROOT / "src" / "beliefscene" / "resources" / "field_test.json"
GOAL_S_PER_ROOM = 0.5


def scenes() -> dict[str, Completion]:
    """The completed scenes to draw, by name (the shipped model; Benevolence gets proposed blind nodes)."""
    demo, _ = example_building(0)
    out = {"demo_building_0": complete_scene(demo, None)}
    if FIELD_TEST.is_file():
        out["field_test"] = complete_scene(load_scene(FIELD_TEST), None)
    if BENEVOLENCE.is_file():
        out["gibson_benevolence"] = complete_scene(load_gibson(BENEVOLENCE), None)
    return out


def draw_rooms(completion: Completion, folder: Path) -> tuple[float, float]:
    """Wall-clock and CPU seconds to draw every room's composition figure, as ``write_figures`` does."""
    rooms = completion.completed.rooms
    names = figure_names([room.id for room in rooms])
    start, cpu = time.perf_counter(), time.process_time()
    for i, room in enumerate(rooms):
        plot_room_composition(room, completion.heatmaps[i], folder / names[i], classes=completion.classes)
    return time.perf_counter() - start, time.process_time() - cpu


def draw_floorplan(completion: Completion, folder: Path) -> tuple[float, float]:
    """Wall-clock and CPU seconds to draw the completed floor plan."""
    start, cpu = time.perf_counter(), time.process_time()
    plot_completed_floorplan(completion.completed, folder / "floorplan.png")
    return time.perf_counter() - start, time.process_time() - cpu


def _median(runs: list[float]) -> float:
    return round(statistics.median(runs), 4)


def measure(completion: Completion, folder: Path, repeats: int) -> dict[str, Any]:
    """One warm-up pass, then ``repeats`` timed passes of the room figures and of the floor plan (CPU
    seconds too: on a shared machine they change less with the other jobs than wall-clock seconds)."""
    folder.mkdir(parents=True, exist_ok=True)
    rooms = len(completion.completed.rooms)
    draw_rooms(completion, folder)
    draw_floorplan(completion, folder)
    per_room = [[t / rooms for t in draw_rooms(completion, folder)] for _ in range(repeats)]
    plan = [draw_floorplan(completion, folder) for _ in range(repeats)]
    return {
        "rooms": rooms,
        "seconds_per_room": _median([wall for wall, _ in per_room]),
        "cpu_seconds_per_room": _median([cpu for _, cpu in per_room]),
        "seconds_per_room_runs": [round(wall, 4) for wall, _ in per_room],
        "seconds_floorplan": _median([wall for wall, _ in plan]),
        "cpu_seconds_floorplan": _median([cpu for _, cpu in plan]),
    }


def main() -> None:
    """Run the benchmark, print seconds per room and write the JSON results."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--keep", type=Path, default=None, help="write the figures here (default: a temp folder)")
    parser.add_argument("--baseline", action="store_true", help="store this run as the baseline")
    args = parser.parse_args()

    completed = scenes()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        run = {name: measure(c, folder / name, args.repeats) for name, c in completed.items()}
    for name, r in run.items():
        verdict = "ok" if r["seconds_per_room"] <= GOAL_S_PER_ROOM else "over the goal"
        print(f"{name:20s} {r['rooms']:3d} rooms  {r['seconds_per_room']:.3f} s/room ({verdict}; CPU "
              f"{r['cpu_seconds_per_room']:.3f} s)  floor plan {r['seconds_floorplan']:.3f} s")  # fmt: skip

    previous = read_json(RESULTS) if RESULTS.is_file() else {}
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    stamp = {"date": time.strftime("%Y-%m-%d %H:%M"), "repeats": args.repeats, "load_average": load, "scenes": run}
    baseline = stamp if args.baseline else previous.get("baseline")
    result: dict[str, Any] = {
        "goal_seconds_per_room": GOAL_S_PER_ROOM,
        "machine": {
            "python": platform.python_version(),
            "cpu": platform.processor() or platform.machine(),
            "numpy": np.__version__,
        },
        "current": stamp,
    }
    if baseline is not None:
        result["baseline"] = baseline
    atomic_write_json(RESULTS, result)
    print(f"-> {RESULTS}")


if __name__ == "__main__":
    main()
