"""Reproduce the README's results: CECI BASE vs BASE+ONT (shipped LLM ontology) vs BASE+ONT (data
ontology), each against the prior and uniform baselines, over several seeds.

    python scripts/experiments.py --out runs/experiments [--buildings 1000] [--seeds 0 1 2]
        [--variants base ont ont-data] [--device auto] [--real DATA...] [--workers 4]

Seed s generates its own procedural dataset (``generate procedural --buildings N --seed s``), trains
each variant with the fast preset and seed s, and evaluates it on the test split (and on every
``--real`` dataset with ``--split all``). Writes ``summary.json`` and ``summary.md`` (mean ± std over
seeds of each run's mean metric) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.data.dataset import build_procedural, load_dataset
from beliefscene.learning.evaluate import evaluate_run
from beliefscene.learning.metrics import METRIC_NAMES
from beliefscene.learning.train import TrainConfig, pick_device, train

VARIANTS = {
    "base": ("base", None),
    "ont": ("ont", None),
    "ont-data": ("ont", "data"),
    "res": ("res", None),
    "conv": ("conv", None),
    "conv-ont": ("conv-ont", None),
}


def _config(data: Path, variant: str, seed: int, epochs: int | None) -> TrainConfig:
    model, ontology = VARIANTS[variant]
    return TrainConfig.for_model(load_dataset(data), model, "fast", seed=seed, ontology=ontology, epochs=epochs)


def _train(job: tuple[str, str, str, int, int | None, str]) -> str:
    """Train one run (in its own process, one CPU thread) unless it finished before; resumes."""
    import torch

    torch.set_num_threads(1)
    data, run, variant, seed, epochs, device = job
    if not Path(run, "done").is_file():
        resume = Path(run, "last.pt").is_file()
        train(
            _config(Path(data), variant, seed, epochs), Path(run), resume=resume, device=pick_device(device), quiet=True
        )
        Path(run, "done").write_text("ok")
    return run


def _evaluate(job: tuple[str, str, str, str]) -> tuple[str, str, dict[str, Any]]:
    import torch

    torch.set_num_threads(1)
    name, run, data, split = job
    report = evaluate_run(run, data, split)
    Path(run, f"report-{Path(data).name}-{split}.json").write_text(json.dumps(report, indent=1))
    return name, str(data), report


def _table(reports: dict[str, list[dict[str, Any]]], title: str) -> list[str]:
    lines = [
        f"### {title}",
        "",
        "| method | " + " | ".join(METRIC_NAMES) + " |",
        "|---" * (len(METRIC_NAMES) + 1) + "|",
    ]
    for name, runs in reports.items():
        cells = []
        for metric in METRIC_NAMES:
            values = np.array([r[metric]["mean"] for r in runs])
            cells.append(f"{values.mean():.4f} ± {values.std(ddof=1) if len(values) > 1 else 0.0:.4f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--buildings", type=int, default=1000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--epochs", type=int, default=None)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--real", type=Path, nargs="*", default=[], help="held-out datasets (evaluated whole)")
    parser.add_argument("--workers", type=int, default=2, help="parallel training / evaluation processes")
    args = parser.parse_args()
    train_jobs, jobs = [], []
    for seed in args.seeds:
        data = args.out / f"data-s{seed}"
        if not (data / "meta.json").is_file():
            build_procedural(args.buildings, data, seed=seed)
        for variant in args.variants:
            run = args.out / f"{variant}-s{seed}"
            train_jobs.append((str(data), str(run), variant, seed, args.epochs, args.device))
            jobs.append((f"{variant}-s{seed}", str(run), str(data), "test"))
            jobs += [(f"{variant}-s{seed}", str(run), str(real), "all") for real in args.real]
    spawn = multiprocessing.get_context("spawn")  # CUDA cannot be used in forked processes
    with ProcessPoolExecutor(args.workers, mp_context=spawn) as pool:
        for run in pool.map(_train, train_jobs):
            print(f"trained {run}", flush=True)
    with ProcessPoolExecutor(args.workers, mp_context=spawn) as pool:
        results = list(pool.map(_evaluate, jobs))
    summary: dict[str, Any] = {"buildings": args.buildings, "seeds": args.seeds, "runs": {}}
    lines = [f"Procedural data ({args.buildings} buildings per seed), seeds {args.seeds}; mean ± std over seeds.", ""]
    for data_kind in ["test"] + [str(r) for r in args.real]:
        per_method: dict[str, list[dict[str, Any]]] = {}
        for name, data, report in results:
            if (data_kind == "test") != (report["split"] == "test") or (data_kind != "test" and data != data_kind):
                continue
            variant = name.rsplit("-s", 1)[0]
            summary["runs"].setdefault(name, {})[data_kind] = report
            per_method.setdefault(variant, []).append(report["methods"]["model"])
            if variant == args.variants[0]:
                for baseline in ("prior", "uniform"):
                    per_method.setdefault(baseline, []).append(report["methods"][baseline])
        title = "procedural test split" if data_kind == "test" else f"held-out {Path(data_kind).name} (all samples)"
        lines += _table(per_method, title)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    (args.out / "summary.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
