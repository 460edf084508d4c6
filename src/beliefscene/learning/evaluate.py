"""Evaluation (``beliefscene evaluate``): the model against the ``prior`` and ``uniform`` baselines, each
also searched with the model's plan (``prior-planned``, ``uniform-planned``: the fair comparison).

Every metric of ``metrics.py`` is computed per room sample (room metrics, on the occupancy maps;
rooms without any ground-truth mass are skipped) or per hidden object (search cost, search cost
over half, hit@10, on the search maps: for the model, the search plans of its search output,
``search.plan_scores``; the baselines rank cells by their maps, as defined), then summarised by
mean, variance, skewness and kurtosis, as in the paper's Tables I-III, and per class (``per_class``:
mean search cost and hit@10 of the hidden objects of each class). ``prior`` is the mean heatmap per
class over the training split of the run's data (stored with the run); ``uniform`` spreads each
class evenly over the room at the class's mean level. ``best_baseline`` names the lowest mean search
cost among the four baselines. ``calibration``: how well the presence probabilities the tool states are
calibrated on the split's buildings (``composition.presence``: ECE, largest bin error, Brier score).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from beliefscene.composition.plans import SIZE_PRIOR_WEIGHT, plan_pairs
from beliefscene.composition.presence import calibration_report
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.grid import check_same_grid
from beliefscene.data.dataset import HeatmapDataset, load_dataset
from beliefscene.learning.batch import BatchBuilder, GraphBatch
from beliefscene.learning.inference import Predictor, load_run
from beliefscene.learning.metrics import METRIC_NAMES, object_metrics, room_metrics, summarise
from beliefscene.ontology import default_ontology

BatchMaps = tuple[NDArray[np.float32], NDArray[np.float32]]
"""A batch's (occupancy, search) arrays, each ``[rooms, C, S, S]`` (``core.completion.Maps`` is a scene's)."""
Method = Callable[[GraphBatch], BatchMaps]
"""A method maps a batch to its occupancy and search heatmaps, each ``[rooms, C, S, S]``."""

PER_CLASS_METRICS = ("search_cost", "hit_at_10")


def baseline_methods(predictor: Predictor) -> dict[str, Method]:
    """The ``prior`` and ``uniform`` baselines of a run."""
    prior = predictor.prior
    uniform = np.broadcast_to(predictor.uniform[:, None, None], prior.shape).astype(np.float32)

    def constant(value: NDArray[np.float32]) -> Method:
        def method(batch: GraphBatch) -> BatchMaps:
            maps = np.broadcast_to(value, (batch.num_rooms, *value.shape))
            return maps, maps

        return method

    return {"prior": constant(prior), "uniform": constant(uniform)}


def model_outputs(predictor: Predictor) -> Method:
    """The trained model's two outputs as they are (occupancy, search distributions)."""

    def method(batch: GraphBatch) -> BatchMaps:
        occupancy, search = predictor.predict_outputs(batch)
        return occupancy.numpy(), search.numpy()

    return method


def planned(method: Method, classes: Sequence[str], size_prior_weight: float = SIZE_PRIOR_WEIGHT) -> Method:
    """A method whose search maps are replaced by their search plans (``search.plan_scores``) for the
    hidden objects' classes (names: ``classes``): the model's ranking, or a planned baseline.
    ``size_prior_weight``: as in ``search.half_size_prior`` (0 for ablations: no size prior)."""

    def wrapped(batch: GraphBatch) -> BatchMaps:
        occupancy, search = method(batch)
        extents = batch.room_size.numpy()
        hidden = batch.hidden_room, batch.hidden_class
        return occupancy, plan_pairs(np.asarray(search), *hidden, extents, classes, size_prior_weight)

    return wrapped


@dataclass
class Values:
    """Per-method metric values: ``metrics[method][metric]`` per room sample or hidden object, and the
    hidden objects' classes (index into the class list) in the order of the object metrics."""

    metrics: dict[str, dict[str, list[float]]]
    object_class: list[int]
    rooms: int

    @property
    def objects(self) -> int:
        return len(self.object_class)


def evaluate_methods(
    dataset: HeatmapDataset, samples: NDArray[np.int64], methods: dict[str, Method], batch_size: int = 32
) -> Values:
    """Per-method lists of per-room / per-object metric values over the samples."""
    builder = BatchBuilder(dataset)
    values: dict[str, dict[str, list[float]]] = {name: defaultdict(list) for name in methods}
    object_class: list[int] = []
    rooms_seen = 0
    bar = tqdm(total=len(samples), desc="evaluating", unit="sample")
    for start in range(0, len(samples), batch_size):
        chunk = samples[start : start + batch_size]
        batch = builder.build(chunk)
        truth = batch.targets.numpy()
        predictions = {name: method(batch) for name, method in methods.items()}
        for room in range(batch.num_rooms):
            has_mass = truth[room].any()
            hidden = np.flatnonzero(batch.hidden_room == room)
            rooms_seen += int(has_mass)
            object_class.extend(batch.hidden_class[hidden].tolist())
            for name, (occupancy, search) in predictions.items():
                if has_mass:
                    for metric, value in room_metrics(truth[room], np.asarray(occupancy[room])).items():
                        if value is not None:
                            values[name][metric].append(value)
                if len(hidden):
                    per_object = object_metrics(batch.hidden_masks[hidden], search[room], batch.hidden_class[hidden])
                    for metric, array in per_object.items():
                        values[name][metric].extend(array.tolist())
        bar.update(len(chunk))
    bar.close()
    return Values(values, object_class, rooms_seen)


def per_class_table(values: Values, classes: tuple[str, ...]) -> dict[str, dict[str, dict[str, float]]]:
    """``{method: {class: {"search_cost": mean, "hit_at_10": mean, "n": count}}}`` over hidden objects."""
    owner = np.asarray(values.object_class, np.int64)
    table: dict[str, dict[str, dict[str, float]]] = {}
    for method, metrics in values.metrics.items():
        columns = {metric: np.asarray(metrics[metric], np.float64) for metric in PER_CLASS_METRICS}
        table[method] = {}
        for c in np.unique(owner):
            mask = owner == c
            row: dict[str, float] = {metric: float(column[mask].mean()) for metric, column in columns.items()}
            row["n"] = int(mask.sum())
            table[method][classes[int(c)]] = row
    return table


def evaluate_run(run: str | Path | None, data: str | Path, split: str = "test") -> dict[str, Any]:
    """The report of ``docs/design.md`` section 6 for a run (None: the shipped model) on a dataset split."""
    return evaluate_predictor(load_run(run), load_dataset(data), split)


def evaluate_predictor(
    predictor: Predictor, dataset: HeatmapDataset, split: str = "test", extra: dict[str, Method] | None = None
) -> dict[str, Any]:
    """The report for a loaded predictor on a dataset split; ``extra`` methods are reported beside
    the model and the baselines (e.g. ``planned`` baselines, for ablations)."""
    data = dataset.path
    check_same_grid((dataset.grid, dataset.classes), (predictor.grid, predictor.classes), path=data)
    samples = dataset.split_samples(split)
    if len(samples) == 0:
        raise BeliefSceneError(f"the {split} split is empty (use --split all for a held-out dataset)", data)
    classes = predictor.config["classes"]
    baselines = baseline_methods(predictor)
    methods: dict[str, Method] = {"model": planned(model_outputs(predictor), classes), **baselines}
    methods.update({f"{name}-planned": planned(method, classes) for name, method in baselines.items()})
    methods.update(extra or {})
    values = evaluate_methods(dataset, samples, methods)
    report: dict[str, Any] = {
        "split": split,
        "samples": values.rooms,
        "graph_samples": len(samples),
        "hidden_objects": values.objects,
        "grid": dataset.grid,
        "run": predictor.source,
        "data": str(data),
        "methods": {
            name: {metric: summarise(found[metric]) for metric in METRIC_NAMES if found[metric]}
            for name, found in values.metrics.items()
        },
        "per_class": per_class_table(values, dataset.classes),
        "calibration": calibration_report(dataset, split, default_ontology()),
    }
    report["best_baseline"] = best_baseline(report["methods"])
    return report


def best_baseline(methods: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """``{"name", "search_cost"}`` of the method other than ``model`` with the lowest mean search cost."""
    costs = {name: m["search_cost"]["mean"] for name, m in methods.items() if name != "model" and "search_cost" in m}
    if not costs:
        return {"name": None, "search_cost": None}
    name = min(costs, key=lambda n: costs[n])
    return {"name": name, "search_cost": costs[name]}


def _width(method: str) -> int:
    """Column width of a method's values: its name and two spaces, at least 12."""
    return max(12, len(method) + 2)


def format_tables(report: dict[str, Any]) -> str:
    """The report as text: a summary (mean per metric and method), then the four statistics per metric."""
    methods = list(report["methods"])
    metrics = [m for m in METRIC_NAMES if m in report["methods"][methods[0]]]
    lines = [
        f"{report['split']} split: {report['samples']} room samples, {report['hidden_objects']} hidden objects, "
        f"grid {report['grid']}",
        "",
        f"{'metric (mean)':<16}"
        + "".join(f"{m:>{_width(m)}}" for m in methods)
        + "   (lower is better, hit@10 higher)",
    ]
    for metric in metrics:
        values = (f"{report['methods'][m][metric]['mean']:>{_width(m)}.4f}" for m in methods)
        lines.append(f"{metric:<16}" + "".join(values))
    for metric in metrics:
        lines += ["", f"{metric + ':':<18}" + "".join(f"{s:>12}" for s in ("mean", "variance", "skewness", "kurtosis"))]
        for m in methods:
            stats = report["methods"][m][metric]
            lines.append(
                f"  {m:<16}" + "".join(f"{stats[s]:>12.4f}" for s in ("mean", "variance", "skewness", "kurtosis"))
            )
    best = report.get("best_baseline") or {}
    if best.get("name") and "model" in report["methods"] and best["search_cost"]:
        model = report["methods"]["model"]["search_cost"]["mean"]
        lines += ["", f"search cost: model {model:.4f}, best baseline {best['name']} {best['search_cost']:.4f} "
                      f"(model / best = {model / best['search_cost']:.3f})"]  # fmt: skip
    calibration = report.get("calibration") or {}
    if calibration.get("claims"):
        lines += ["", f"presence probabilities (P(an unseen one is in the room), {calibration['claims']} claims): "
                      f"ECE {calibration['ece']:.4f} (claims >= 0.1), largest bin error "
                      f"{calibration['max_bin_error']:.4f}, Brier {calibration['brier']:.4f}"]  # fmt: skip
    if report.get("per_class"):
        lines += ["", format_per_class(report["per_class"])]
    return "\n".join(lines)


def format_per_class(per_class: dict[str, dict[str, dict[str, float]]]) -> str:
    """The per-class table as text: hidden objects, then mean search cost and hit@10 per method."""
    methods = list(per_class)
    width = max(12, *(len(m) + 2 for m in methods))
    classes = sorted(per_class[methods[0]], key=lambda c: -per_class[methods[0]][c]["n"])
    lines = [
        "per class (hidden objects; search cost, lower is better | hit@10, higher is better):",
        f"{'class':<16}{'n':>6}  " + "".join(f"{m:>{width}}" for m in methods) + "  |"
        + "".join(f"{m:>{width}}" for m in methods),
    ]  # fmt: skip
    for c in classes:
        rows = [per_class[m][c] for m in methods]
        lines.append(
            f"{c:<16}{rows[0]['n']:>6}  " + "".join(f"{r['search_cost']:>{width}.3f}" for r in rows) + "  |"
            + "".join(f"{r['hit_at_10']:>{width}.3f}" for r in rows)
        )  # fmt: skip
    return "\n".join(lines)
