"""Benchmark: rasterisation + BSG sample building (room samples per second, one core), batch
materialisation, and dataset generation of 1000 procedural buildings with all cores.

    python benchmarks/bench_dataset.py [--buildings 1000]

Prints the numbers and writes them to benchmarks/results/dataset.json.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from beliefscene.data.dataset import build_procedural, encode_building, load_dataset
from beliefscene.learning.batch import BatchBuilder
from beliefscene.procedural import building_seed, generate_building


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--buildings", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    results: dict[str, float] = {}

    scenes = [generate_building(building_seed(0, i)) for i in range(100)]
    rooms = sum(len(s.rooms) for s in scenes)
    samples_per_building = 4
    started = time.perf_counter()
    for i, scene in enumerate(scenes):
        encode_building(scene, grid=16, samples=samples_per_building, seed=i)
    seconds = time.perf_counter() - started
    results["rasterise_rooms_per_s"] = rooms / seconds
    results["room_samples_per_s"] = rooms * samples_per_building / seconds
    print(
        f"rasterise + ground truth + samples: {rooms / seconds:,.0f} rooms/s, "
        f"{rooms * samples_per_building / seconds:,.0f} room samples/s (one core, S=16, 35 classes)"
    )

    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        build_procedural(args.buildings, Path(tmp) / "data", seed=0, workers=os.cpu_count() or 1)
        results["generate_seconds"] = time.perf_counter() - started
        results["generate_buildings"] = args.buildings
        dataset = load_dataset(Path(tmp) / "data")
        summary = dataset.meta["summary"]
        results["generate_room_samples"] = summary["samples"]
        results["disk_bytes"] = summary["disk_bytes"]
        results["bytes_per_room_sample"] = summary["disk_bytes"] / summary["samples"]
        print(
            f"generate procedural --buildings {args.buildings}: {results['generate_seconds']:.1f} s "
            f"({os.cpu_count()} workers), {summary['samples']} room samples, "
            f"{summary['disk_bytes'] / 1e6:.1f} MB = {results['bytes_per_room_sample']:.0f} B per room sample "
            f"(100 000 room samples -> {results['bytes_per_room_sample'] * 1e5 / 1e9:.3f} GB)"
        )
        started = time.perf_counter()
        load_dataset(Path(tmp) / "data")
        results["load_seconds"] = time.perf_counter() - started
        builder = BatchBuilder(dataset)
        batches = [np.arange(i, i + 32) for i in range(0, min(dataset.num_samples - 32, 32 * 40), 32)]
        started = time.perf_counter()
        built_rooms = sum(builder.build(b).num_rooms for b in batches)
        results["materialise_room_samples_per_s"] = built_rooms / (time.perf_counter() - started)
        print(
            f"load: {results['load_seconds']:.2f} s; batch materialisation: "
            f"{results['materialise_room_samples_per_s']:,.0f} room samples/s"
        )
    out = Path(__file__).parent / "results" / "dataset.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
