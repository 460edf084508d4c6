"""How fast ``beliefscene bag`` completes a recorded run: milliseconds per graph version, with and without
``--target`` (the plan runs the model a second time), one torch thread.

    python benchmarks/bench_bag.py [--versions 10] [--seed 3]

A procedural house (``generate_building``) grows by one room per version (the last ``--versions`` sizes up to
the whole house), recorded as ``hydra_msgs/msg/DsgUpdate`` messages in an MCAP bag, then completed by
``complete_bag``. Writes ``benchmarks/results/bag.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch

from beliefscene.io.dsg_writer import scene_to_dsg
from beliefscene.io.ros_bag import DSG_UPDATE, BagWriter, dsg_update
from beliefscene.learning.inference import load_run
from beliefscene.pipeline.bag import complete_bag
from beliefscene.procedural import generate_building

RESULTS = Path(__file__).resolve().parent / "results" / "bag.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--versions", type=int, default=10)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    predictor = load_run(None)
    scene = generate_building(args.seed, "house")
    sizes = list(range(max(1, len(scene.rooms) - args.versions + 1), len(scene.rooms) + 1))
    results: dict[str, object] = {"building": scene.id, "rooms": sizes, "torch_threads": 1}
    with tempfile.TemporaryDirectory() as folder:
        with BagWriter(Path(folder) / "in", "mcap") as bag:
            for i, size in enumerate(sizes):
                kept = {room.id for room in scene.rooms[:size]}
                edges = tuple(e for e in scene.edges if set(e) <= kept)
                version = replace(scene, rooms=scene.rooms[:size], edges=edges)
                graph, _ = scene_to_dsg(version)
                time_ns = (1_700_000_000 + i) * 10**9
                bag.write("/hydra/backend/dsg", DSG_UPDATE, time_ns, dsg_update((time_ns // 10**9, 0), "map",
                                                                                graph.to_binary(), i))  # fmt: skip
        for name, target in (("complete", None), ("complete_and_plan", "microwave")):
            began = time.perf_counter()
            run = complete_bag(Path(folder) / "in", Path(folder) / name, predictor, target, progress=False, echo=False)
            elapsed = time.perf_counter() - began
            per_version = 1000 * elapsed / max(1, run.completed)
            results[name] = {"versions": run.completed, "seconds": round(elapsed, 2),
                             "ms_per_version": round(per_version)}  # fmt: skip
            print(f"{name}: {run.completed} versions of {sizes[0]}-{sizes[-1]} rooms, {per_version:.0f} ms a version")
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    print(f"-> {RESULTS}", file=sys.stderr)


if __name__ == "__main__":
    main()
