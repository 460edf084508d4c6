"""Benchmark: CECI inference latency (a 50-room building, one core, after warm-up; float32 and
bfloat16 autocast; both outputs, occupancy and search; and the shipped model's
``Predictor.predict_outputs``, its prior share included), the search plan of one blind node,
training throughput and peak memory of training on ~50 000 room samples.

    python benchmarks/bench_model.py [--model search|conv|res|base] [--hidden H] [--batches 40]

Prints the numbers and writes them to benchmarks/results/model-MODEL.json.
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.data.dataset import build_procedural
from beliefscene.learning.batch import GraphBatch, scene_to_batch
from beliefscene.learning.inference import keep_freed_memory, load_run
from beliefscene.learning.models import CECI, build_model


def fifty_room_building() -> SceneGraph:
    rng = np.random.default_rng(0)
    rooms = []
    for i in range(50):
        x0, y0 = (i % 10) * 5.0, (i // 10) * 5.0
        objects = tuple(
            ObjectNode(f"o{i}_{j}", str(rng.choice(["bed", "chair", "table", "lamp", "window", "door"])),
                       (x0 + rng.uniform(0.5, 4.5), y0 + rng.uniform(0.5, 4.5), 0.5), (0.6, 0.6, 0.8))
            for j in range(8)
        )  # fmt: skip
        rooms.append(Room(f"r{i}", Bounds((x0, y0, 0.0), (x0 + 5.0, y0 + 5.0, 2.5)), objects=objects))
    edges = tuple((f"r{i}", f"r{i + 1}") for i in range(49))
    return SceneGraph("bench", tuple(rooms), edges=edges)


def inference_ms(model: torch.nn.Module, batch: GraphBatch, bfloat16: bool, repeats: int = 60) -> list[float]:
    """Wall times of ``repeats`` forward passes after 5 warm-up passes (milliseconds)."""
    with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bfloat16):
        return wall_ms(lambda: model(batch, with_search=True), repeats)


def wall_ms(call: Callable[[], object], repeats: int = 60) -> list[float]:
    """Wall times of ``repeats`` calls after 5 warm-up calls (milliseconds)."""
    for _ in range(5):
        call()
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        call()
        times.append(1000 * (time.perf_counter() - started))
    return times


def median_plan_ms(repeats: int = 20) -> float:
    """Median wall time of the search plan of one class map (one blind node's candidates), milliseconds."""
    from beliefscene.composition.plans import plan_scores

    q = np.random.default_rng(0).random((1, 16, 16))
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        plan_scores(q)
        times.append(time.perf_counter() - started)
    return 1000 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default="search", help="registry name: search, conv, res, base")
    parser.add_argument("--hidden", type=int, default=None, help="default: the model's own (base 256, conv 128)")
    parser.add_argument("--batches", type=int, default=40)
    parser.add_argument("--buildings", type=int, default=1250, help="~50 000 training room samples")
    args = parser.parse_args()
    torch.set_num_threads(1)
    keep_freed_memory()  # as load_run does for every model the product runs
    results: dict[str, Any] = {"model": args.model}
    sizes = {} if args.hidden is None else {"hidden": args.hidden}
    model = build_model(args.model, num_classes=35, grid=16, **sizes).eval()
    assert isinstance(model, CECI)
    results["hidden"] = model.gcn.convs[0].out_channels
    results["parameters"] = sum(p.numel() for p in model.parameters())
    batch = scene_to_batch(fifty_room_building(), 16)
    for precision in ("float32", "bfloat16"):
        times = inference_ms(model, batch, bfloat16=precision == "bfloat16")
        median, p90 = np.percentile(times, [50, 90])
        results[f"inference_50_rooms_ms_median_{precision}"] = median
        results[f"inference_50_rooms_ms_p90_{precision}"] = p90
        print(
            f"inference, 50-room building, 1 thread, {precision}: median {median:.1f} ms, 90th percentile "
            f"{p90:.1f} ms ({results['parameters'] / 1e6:.1f} M parameters)"
        )

    if args.model == "search" and args.hidden is None:  # what ships: the packaged weights, prior share included
        shipped = load_run(None)
        times = wall_ms(lambda: shipped.predict_outputs(batch))
        results["shipped_predict_outputs_50_rooms_ms_median"] = float(np.median(times))
        results["shipped_search_prior_share"] = shipped.search_prior_share
        print(f"the shipped model's predict_outputs (prior share {shipped.search_prior_share:g}), 50 rooms, 1 thread: "
              f"median {np.median(times):.1f} ms")  # fmt: skip

    results["plan_one_blind_node_ms_median"] = median_plan_ms()
    print(f"search plan of one blind node: median {results['plan_one_blind_node_ms_median']:.1f} ms")

    with tempfile.TemporaryDirectory() as tmp:
        dataset = build_procedural(args.buildings, Path(tmp) / "data", seed=0)
        from beliefscene.learning.batch import BatchBuilder

        builder = BatchBuilder(dataset)
        results["train_room_samples"] = dataset.meta["summary"]["splits"]["train"]
        samples = dataset.split_samples("train")
        model = build_model(args.model, num_classes=35, grid=16, **sizes).train()
        optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
        rooms, started = 0, time.perf_counter()
        for i in range(args.batches):
            b = builder.build(samples[i * 32 : (i + 1) * 32])
            loss = torch.nn.functional.mse_loss(model(b), b.targets)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            rooms += b.num_rooms
        seconds = time.perf_counter() - started
    results["train_room_samples_per_s"] = rooms / seconds
    results["train_graph_samples_per_s"] = args.batches * 32 / seconds
    results["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"training (batch 32 buildings, 1 thread): {results['train_room_samples_per_s']:.0f} room samples/s, "
        f"{results['train_graph_samples_per_s']:.1f} building samples/s; dataset of "
        f"{results['train_room_samples']} training room samples; peak RSS {results['peak_rss_mb']:.0f} MB"
    )
    out = Path(__file__).parent / "results" / f"model-{args.model}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
