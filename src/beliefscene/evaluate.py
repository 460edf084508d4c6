"""Evaluation (``beliefscene evaluate``): the model against the ``prior`` and ``uniform`` baselines.

Every metric of ``metrics.py`` is computed per room sample (room metrics; rooms without any
ground-truth mass are skipped) or per hidden object (search cost, hit@10), then summarised by mean,
variance, skewness and kurtosis, as in the paper's Tables I-III. ``prior`` is the mean heatmap per
class over the training split of the run's data (stored with the run); ``uniform`` spreads each
class evenly over the room at the class's mean level.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from beliefscene.dataset import HeatmapDataset, load_dataset
from beliefscene.errors import BeliefSceneError
from beliefscene.files import atomic_write_text
from beliefscene.graph import BatchBuilder, GraphBatch
from beliefscene.inference import Predictor, load_run
from beliefscene.metrics import METRIC_NAMES, object_metrics, room_metrics, summarise

Method = Callable[[GraphBatch], NDArray[np.float32]]
"""A method maps a batch to heatmaps ``[rooms, C, S, S]``."""


def baseline_methods(predictor: Predictor) -> dict[str, Method]:
    """The ``prior`` and ``uniform`` baselines of a run."""
    prior = predictor.prior
    uniform = np.broadcast_to(predictor.uniform[:, None, None], prior.shape).astype(np.float32)

    def constant(value: NDArray[np.float32]) -> Method:
        return lambda batch: np.broadcast_to(value, (batch.num_rooms, *value.shape))

    return {"prior": constant(prior), "uniform": constant(uniform)}


def evaluate_methods(
    dataset: HeatmapDataset, samples: NDArray[np.int64], methods: dict[str, Method], batch_size: int = 32
) -> tuple[dict[str, dict[str, list[float]]], int, int]:
    """Per-method lists of per-room / per-object metric values; also the rooms and hidden objects seen."""
    builder = BatchBuilder(dataset)
    values: dict[str, dict[str, list[float]]] = {name: defaultdict(list) for name in methods}
    rooms_seen = objects_seen = 0
    bar = tqdm(total=len(samples), desc="evaluating", unit="sample")
    for start in range(0, len(samples), batch_size):
        chunk = samples[start : start + batch_size]
        batch = builder.build(chunk)
        truth = batch.targets.numpy()
        predictions = {name: np.asarray(method(batch)) for name, method in methods.items()}
        for room in range(batch.num_rooms):
            has_mass = truth[room].any()
            hidden = np.flatnonzero(batch.hidden_room == room)
            rooms_seen += int(has_mass)
            objects_seen += len(hidden)
            for name, heatmaps in predictions.items():
                if has_mass:
                    for metric, value in room_metrics(truth[room], heatmaps[room]).items():
                        if value is not None:
                            values[name][metric].append(value)
                if len(hidden):
                    per_object = object_metrics(batch.hidden_masks[hidden], heatmaps[room], batch.hidden_class[hidden])
                    for metric, array in per_object.items():
                        values[name][metric].extend(array.tolist())
        bar.update(len(chunk))
    bar.close()
    return values, rooms_seen, objects_seen


def evaluate_run(run: str | Path | None, data: str | Path, split: str = "test") -> dict[str, Any]:
    """The report of DESIGN.md section 5 for a run (None: the shipped model) on a dataset split."""
    return evaluate_predictor(load_run(run), load_dataset(data), split)


def evaluate_predictor(predictor: Predictor, dataset: HeatmapDataset, split: str = "test") -> dict[str, Any]:
    """The report for a loaded predictor on a dataset split."""
    data = dataset.path
    if dataset.grid != predictor.grid or dataset.classes != predictor.classes:
        raise BeliefSceneError(
            f"dataset grid/classes ({dataset.grid}, {len(dataset.classes)}) do not match the run's "
            f"({predictor.grid}, {len(predictor.classes)})",
            data,
        )
    samples = dataset.split_samples(split)
    if len(samples) == 0:
        raise BeliefSceneError(f"the {split} split is empty (use --split all for a held-out dataset)", data)
    methods: dict[str, Method] = {"model": lambda batch: predictor.predict_batch(batch).numpy()}
    methods.update(baseline_methods(predictor))
    values, rooms, objects = evaluate_methods(dataset, samples, methods)  # the model under inference_mode
    report: dict[str, Any] = {
        "split": split,
        "samples": rooms,
        "graph_samples": len(samples),
        "hidden_objects": objects,
        "grid": dataset.grid,
        "run": predictor.source,
        "data": str(data),
        "methods": {
            name: {metric: summarise(values[name][metric]) for metric in METRIC_NAMES if values[name][metric]}
            for name in methods
        },
    }
    return report


def format_tables(report: dict[str, Any]) -> str:
    """The report as text: a summary (mean per metric and method), then the four statistics per metric."""
    methods = list(report["methods"])
    metrics = [m for m in METRIC_NAMES if m in report["methods"][methods[0]]]
    lines = [
        f"{report['split']} split: {report['samples']} room samples, {report['hidden_objects']} hidden objects, "
        f"grid {report['grid']}",
        "",
        f"{'metric (mean)':<16}" + "".join(f"{m:>12}" for m in methods) + "   (lower is better, hit@10 higher)",
    ]
    for metric in metrics:
        lines.append(f"{metric:<16}" + "".join(f"{report['methods'][m][metric]['mean']:>12.4f}" for m in methods))
    for metric in metrics:
        lines += ["", f"{metric + ':':<14}" + "".join(f"{s:>12}" for s in ("mean", "variance", "skewness", "kurtosis"))]
        for m in methods:
            stats = report["methods"][m][metric]
            lines.append(
                f"  {m:<12}" + "".join(f"{stats[s]:>12.4f}" for s in ("mean", "variance", "skewness", "kurtosis"))
            )
    return "\n".join(lines)


def cli_evaluate(args: Any) -> int:
    """``beliefscene evaluate --run R --data D [--split S] --out REPORT.json``."""
    report = evaluate_run(args.run, args.data, args.split)
    atomic_write_text(args.out, json.dumps(report, indent=1) + "\n")
    print(format_tables(report))
    print(f"\nreport written to {args.out}")
    return 0
