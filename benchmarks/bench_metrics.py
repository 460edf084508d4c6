"""Time every evaluation metric on synthetic rooms: 2000 samples x 3 methods (model-like, prior-like, uniform).

Rooms: S = 16, 35 classes, about 6 present per room as sparse maps made of a few rectangles,
about 2 hidden objects per room. Prints per-metric time and the time of a whole evaluation
(``room_metrics`` + ``object_metrics`` + ``summarise``), and writes ``benchmarks/results/metrics.json``.

    python benchmarks/bench_metrics.py [--samples 2000] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from beliefscene.learning.metrics import (
    METRIC_NAMES,
    OBJECT_METRICS,
    ROOM_METRICS,
    object_metrics,
    room_metrics,
    summarise,
)

GRID = 16
CLASSES = 35
RESULTS = Path(__file__).resolve().parent / "results" / "metrics.json"


@dataclass(frozen=True)
class Sample:
    """One synthetic room: ground truth ``[C, S, S]``, hidden footprints ``[h, S, S]`` and their classes ``[h]``."""

    truth: NDArray[np.float64]
    footprints: NDArray[np.bool_]
    classes: NDArray[np.int64]


def make_sample(rng: np.random.Generator) -> Sample:
    """A sparse room of ~6 classes, each 1-3 rectangles; ~2 of its objects hidden."""
    truth = np.zeros((CLASSES, GRID, GRID))
    rects: list[tuple[int, NDArray[np.bool_]]] = []
    for cls in rng.choice(CLASSES, int(rng.integers(4, 9)), replace=False):
        for _ in range(int(rng.integers(1, 4))):
            r0, c0 = rng.integers(0, GRID, 2)
            h, w = rng.integers(1, 5, 2)
            mask = np.zeros((GRID, GRID), bool)
            mask[r0 : r0 + h, c0 : c0 + w] = True
            truth[cls] = np.maximum(truth[cls], mask * rng.choice([0.5, 0.75, 1.0]))
            rects.append((int(cls), mask))
    hidden = rng.choice(len(rects), min(len(rects), int(rng.integers(1, 4))), replace=False)
    return Sample(
        truth=truth,
        footprints=np.stack([rects[i][1] for i in hidden]),
        classes=np.array([rects[i][0] for i in hidden], np.int64),
    )


def methods(rng: np.random.Generator) -> dict[str, Callable[[Sample], NDArray[np.float64]]]:
    """Predictors ``[C, S, S]``: a noisy blurred truth, one dense class prior, and a uniform map."""
    prior = gaussian_filter(rng.random((CLASSES, GRID, GRID)) * 0.2, (0, 3, 3))
    uniform = np.broadcast_to(prior.mean((1, 2), keepdims=True), prior.shape).copy()

    def model(sample: Sample) -> NDArray[np.float64]:
        noise = rng.exponential(0.01, sample.truth.shape)
        return np.clip(0.8 * gaussian_filter(sample.truth, (0, 0.8, 0.8)) + noise, 0.0, 1.0)

    return {"model": model, "prior": lambda _: prior, "uniform": lambda _: uniform}


def main() -> None:
    """Run the benchmark and write the JSON results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    samples = [make_sample(rng) for _ in range(args.samples)]
    predictors = methods(rng)
    preds = {name: [fn(s) for s in samples] for name, fn in predictors.items()}

    per_metric: dict[str, float] = {}
    for name, fn in ROOM_METRICS.items():
        start = time.perf_counter()
        for method in preds:
            for s, p in zip(samples, preds[method], strict=True):
                fn(s.truth, p)
        per_metric[name] = time.perf_counter() - start
    for name, ofn in OBJECT_METRICS.items():
        start = time.perf_counter()
        for method in preds:
            for s, p in zip(samples, preds[method], strict=True):
                ofn(s.footprints, p[s.classes])
        per_metric[name] = time.perf_counter() - start

    start, cpu_start = time.perf_counter(), time.process_time()
    report: dict[str, dict[str, dict[str, float]]] = {}
    for method in preds:
        values: dict[str, list[float | None]] = {name: [] for name in METRIC_NAMES}
        for s, p in zip(samples, preds[method], strict=True):
            for name, value in room_metrics(s.truth, p).items():
                values[name].append(value)
            for name, arr in object_metrics(s.footprints, p, s.classes).items():
                values[name].extend(float(v) for v in arr)
        report[method] = {name: summarise(values[name]) for name in METRIC_NAMES}
    total, cpu_total = time.perf_counter() - start, time.process_time() - cpu_start

    print(f"{args.samples} samples x {len(preds)} methods, S={GRID}, C={CLASSES}")
    for name in METRIC_NAMES:
        print(f"  {name:16s} {per_metric[name]:8.2f} s")
    print(f"  {'sum of metrics':16s} {sum(per_metric.values()):8.2f} s")
    print(f"  {'full evaluation':16s} {total:8.2f} s ({cpu_total:.2f} s CPU; room_metrics, object_metrics, summarise)")
    for method, stats in report.items():
        print(f"  {method:8s} " + "  ".join(f"{n}={stats[n]['mean']:.4f}" for n in METRIC_NAMES))

    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "samples": args.samples,
                "methods": list(preds),
                "grid": GRID,
                "classes": CLASSES,
                "seconds_per_metric": {k: round(v, 3) for k, v in per_metric.items()},
                "seconds_full_evaluation": round(total, 3),
                "cpu_seconds_full_evaluation": round(cpu_total, 3),
                "machine": {"python": platform.python_version(), "cpu": platform.processor() or platform.machine()},
                "report": report,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
