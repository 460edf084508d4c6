"""``beliefscene lab choose-prior-share``: a run's ``search_prior_share``, chosen on procedural validation
data, written into the run.

    beliefscene lab choose-prior-share RUN --data DATASET [--split val] [--shares 0 0.05 0.1 0.2 0.3 0.5]
        [--write] [--out choose_prior_share.json]

The search distributions a run predicts are mixed with its class prior map (``prior.npz``: the mean
map of each class over the training split), ``(1 - a) q + a prior_c``
(``learning.inference.Predictor.predict_outputs``). For each share ``a`` this measures the mean search cost of
the hidden objects of ``--split`` of ``DATASET`` (the run's own procedural dataset: its validation
split was never trained on), searched with the model's plan as ``evaluate`` does, and picks the
lowest. Never run it on real buildings: they are for measuring the result. ``--write`` stores the
chosen share in ``RUN/config.json`` (``beliefscene lab export-model`` carries it into the shipped model).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.core.files import atomic_write_json
from beliefscene.data.dataset import load_dataset
from beliefscene.lab.common import LabParser
from beliefscene.learning.evaluate import evaluate_methods, model_outputs, planned
from beliefscene.learning.inference import Predictor, load_run
from beliefscene.learning.run import SEARCH_PRIOR_SHARE, RunFolder, read_config

SHARES = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5)


def with_share(predictor: Predictor, share: float) -> Predictor:
    """The predictor with ``share`` of the prior in its search distributions (same model object)."""
    return replace(predictor, config={**predictor.config, SEARCH_PRIOR_SHARE: share})


def measure(run: Path, data: Path, split: str, shares: tuple[float, ...]) -> dict[str, Any]:
    """Mean search cost and the share of searches over half the room, per share."""
    predictor = load_run(run)
    dataset = load_dataset(data)
    classes = predictor.config["classes"]
    methods = {f"{share:g}": planned(model_outputs(with_share(predictor, share)), classes) for share in shares}
    values = evaluate_methods(dataset, dataset.split_samples(split), methods)
    costs = {
        name: {
            "search_cost": float(np.mean(found["search_cost"])),
            "search_over_half": float(np.mean(found["search_over_half"])),
        }
        for name, found in values.metrics.items()
    }
    chosen = min(costs, key=lambda name: costs[name]["search_cost"])
    return {
        "run": str(run),
        "data": str(data),
        "split": split,
        "hidden_objects": values.objects,
        "by_share": costs,
        "chosen": float(chosen),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = LabParser("choose-prior-share", __doc__)
    parser.add_argument("run", type=Path, help="run folder written by `beliefscene train`")
    parser.add_argument("--data", type=Path, required=True, help="the run's procedural dataset")
    parser.add_argument("--split", default="val", help="split to choose on (never test, never real data)")
    parser.add_argument("--shares", type=float, nargs="+", default=list(SHARES), help="shares to try, in [0, 1)")
    parser.add_argument("--write", action="store_true", help="store the chosen share in RUN/config.json")
    parser.add_argument("--out", type=Path, default=None, help="JSON file for the measurements")
    args = parser.parse_args(argv)
    if not all(0.0 <= share < 1.0 for share in args.shares):
        parser.error("--shares must lie in [0, 1)")
    result = measure(args.run, args.data, args.split, tuple(args.shares))
    for name, row in result["by_share"].items():
        print(f"share {name:>5}: search cost {row['search_cost']:.4f}, over half {row['search_over_half']:.4f}")
    print(f"chosen: {result['chosen']:g} ({result['hidden_objects']} hidden objects, {args.split} split)")
    if args.out:
        atomic_write_json(args.out, result)
    if args.write:
        folder = RunFolder(args.run)
        folder.write_config({**read_config(folder.config), SEARCH_PRIOR_SHARE: result["chosen"]})
        print(f"wrote {SEARCH_PRIOR_SHARE} = {result['chosen']:g} into {folder.config}")
    return 0
