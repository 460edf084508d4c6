"""Ablation of the sim-to-real changes: which one buys how much search cost on real buildings.

    python scripts/ablation.py --out runs/ablation [--buildings 600] [--epochs 6] [--seeds 0 1 2]
        [--workers 2] [--shared ../shared/data]

Per seed: two procedural datasets of ``--buildings`` buildings (one BSG sample each), plain
(``generate procedural --plain``) and domain-randomised (the default); three runs with the fast
preset: ``conv`` on the plain data (version 1's recipe), ``conv`` on the randomised data, and the
shipped architecture ``search`` on the randomised data. Each run is evaluated on the real datasets
of ``real_check.py`` and on its own procedural test split, with and without the search plan
(``no plan``: cells ranked by the model's search map, as version 1 did) and with the plan but
without its size prior (``plan, no size prior``: every half-size equally likely). Prints mean ± std over
seeds of the mean search cost, its ratio to uniform's, ``search_over_half`` and hit@10, and writes
``summary.json`` / ``summary.md`` into ``--out``. Finished runs are reused.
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
from beliefscene.learning.evaluate import evaluate_predictor, model_outputs, planned
from beliefscene.learning.inference import load_run
from beliefscene.learning.train import TrainConfig, train

VARIANTS = {"conv, plain data": ("conv", "plain"), "conv, randomised": ("conv", "real"), "search": ("search", "real")}
METRICS = ("search_cost", "search_over_half", "hit_at_10")


def _train(job: tuple[str, str, str, int, int]) -> str:
    import torch

    torch.set_num_threads(1)
    data, run, model, seed, epochs = job
    if not Path(run, "done").is_file():
        config = TrainConfig.for_model(load_dataset(data), model, "fast", seed=seed, epochs=epochs)
        train(config, Path(run), resume=Path(run, "last.pt").is_file(), quiet=True)
        Path(run, "done").write_text("ok\n")
    return run


def main() -> int:
    from real_check import DEFAULT_SHARED, real_datasets

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--buildings", type=int, default=600)
    parser.add_argument("--epochs", type=int, default=6)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--shared", type=Path, default=DEFAULT_SHARED)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = []
    for seed in args.seeds:
        for kind in ("plain", "real"):
            data = args.out / f"data-{kind}-s{seed}"
            if not (data / "meta.json").is_file():
                build_procedural(
                    args.buildings, data, seed=seed, samples=1, workers=args.workers, realism=kind == "real"
                )
        for model, kind in VARIANTS.values():
            run = args.out / f"{model}-{kind}-s{seed}"
            jobs.append((str(args.out / f"data-{kind}-s{seed}"), str(run), model, seed, args.epochs))
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_train, jobs))
    real = real_datasets(args.shared, args.out / "real", samples=16) if args.shared.is_dir() else {}
    results: dict[str, dict[str, dict[str, list[float]]]] = {}
    for data, run, model, _, _ in jobs:
        variant = next(n for n, (m, k) in VARIANTS.items() if m == model and f"-{k}-" in run)
        predictor = load_run(run)
        targets = {**real, "procedural test": Path(data)}
        for source, path in targets.items():
            split = "test" if source == "procedural test" else "all"
            unplanned, classes = model_outputs(predictor), predictor.config["classes"]
            extra = {"no plan": unplanned, "plan, no size prior": planned(unplanned, classes, size_prior_weight=0.0)}
            report: dict[str, Any] = evaluate_predictor(predictor, load_dataset(path), split, extra)
            uniform = report["methods"]["uniform"]["search_cost"]["mean"]
            for method in ("model", "plan, no size prior", "no plan", "uniform", "prior"):
                row = results.setdefault(source, {}).setdefault(f"{variant} | {method}", {})
                for metric in METRICS:
                    row.setdefault(metric, []).append(report["methods"][method][metric]["mean"])
                row.setdefault("x uniform", []).append(report["methods"][method]["search_cost"]["mean"] / uniform)
    lines = []
    for source, rows in results.items():
        header = "| run / ranking | search cost | x uniform | search_over_half | hit@10 |"
        lines += [f"\n**{source}** (mean ± std over seeds {args.seeds})", "", header, "|---|---|---|---|---|"]
        for name, values in rows.items():
            cells = [f"{np.mean(values[m]):.4f} ± {np.std(values[m]):.4f}" for m in (*METRICS[:1], "x uniform")]
            cells += [f"{np.mean(values[m]):.3f} ± {np.std(values[m]):.3f}" for m in METRICS[1:]]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    (args.out / "summary.md").write_text(text)
    (args.out / "summary.json").write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
