"""Validate runs on every real building in ``../shared/data``: one table, model vs prior vs uniform.

    python scripts/real_check.py [RUN ...] [--shared ../shared/data] [--samples 4] [--out real_check.json]

Without a RUN, checks the shipped model. Real sources, each a dataset built as a user would with
``beliefscene generate`` (``--split all``): the three Gibson 3D Scene Graph buildings together, and
the Matterport3D house. ``--samples`` is the number of BSG samples per building (``generate``'s
``--samples-per-building``; 4 is its default, more samples give less noisy means). Prints, per
source and method (the model, ``prior``, ``uniform`` and the same two searched with the model's plan,
``prior-planned`` and ``uniform-planned``): mean search cost, its ratio to the best baseline's,
``search_over_half``, hit@10 and the 2-D EMD (``--per-class``: then the per-class tables).
Skips cleanly (exit 0, a message) when the shared data folder is absent. Writes every report to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from beliefscene.core.errors import Issues
from beliefscene.data.dataset import build_from_scenes
from beliefscene.io.registry import iter_source
from beliefscene.learning.evaluate import evaluate_predictor, format_per_class
from beliefscene.learning.inference import load_run

DEFAULT_SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"

SOURCES: dict[str, tuple[str, str]] = {
    "gibson (3 buildings)": ("gibson", "gibson3dsg/3DSceneGraph_*.npz"),
    "mp3d 17DRP5sb8fy": ("mp3d", "mp3d/17DRP5sb8fy.house"),
}
"""Real source name -> (generate source, glob under the shared data folder)."""


def real_datasets(shared: Path, folder: Path, samples: int, seed: int = 0) -> dict[str, Path]:
    """Build the dataset of every real source found under ``shared`` into ``folder``."""
    built: dict[str, Path] = {}
    for name, (kind, pattern) in SOURCES.items():
        files = sorted(str(p) for p in shared.glob(pattern))
        if not files:
            continue
        out = folder / kind
        build_from_scenes(iter_source(kind, files, Issues()), out, kind, seed=seed, samples=samples, workers=1)
        built[name] = out
    return built


def table(reports: dict[str, dict[str, dict[str, Any]]]) -> str:
    """One text table: rows (run, source, method), columns the search metrics and the 2-D EMD."""
    head = f"{'run':<28}{'source':<22}{'method':<17}{'search':>8}{'x best':>8}{'>half':>7}{'hit@10':>8}{'emd2d':>8}"
    lines = [head, "-" * len(head)]
    for run, by_source in reports.items():
        for source, report in by_source.items():
            methods = report["methods"]
            best = report["best_baseline"]["search_cost"]
            for method, values in methods.items():
                cost = values["search_cost"]["mean"]
                lines.append(
                    f"{run[-28:]:<28}{source:<22}{method:<17}{cost:>8.4f}{cost / best:>8.3f}"
                    f"{values['search_over_half']['mean']:>7.3f}{values['hit_at_10']['mean']:>8.3f}"
                    f"{values['wasserstein_2d']['mean']:>8.4f}"
                )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="*", help="run folders (default: the shipped model)")
    parser.add_argument("--shared", type=Path, default=DEFAULT_SHARED, help="the shared real data folder")
    parser.add_argument("--samples", type=int, default=4, help="BSG samples per building")
    parser.add_argument("--seed", type=int, default=0, help="seed of the samples")
    parser.add_argument("--out", type=Path, default=None, help="JSON file for all reports")
    parser.add_argument("--per-class", action="store_true", help="print the per-class table of each report")
    args = parser.parse_args()
    if not args.shared.is_dir():
        print(f"skipped: no real data at {args.shared}")
        return 0
    runs = args.runs or [None]
    reports: dict[str, dict[str, dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        datasets = real_datasets(args.shared, Path(tmp), args.samples, args.seed)
        if not datasets:
            print(f"skipped: no Gibson or Matterport files under {args.shared}")
            return 0
        from beliefscene.data.dataset import load_dataset

        for run in runs:
            predictor = load_run(run)
            name = "shipped" if run is None else str(run)
            reports[name] = {src: evaluate_predictor(predictor, load_dataset(d), "all") for src, d in datasets.items()}
    print(table(reports))
    if args.per_class:
        for run, by_source in reports.items():
            for source, report in by_source.items():
                print(f"\n{run} on {source}:\n{format_per_class(report['per_class'])}")
    if args.out:
        args.out.write_text(json.dumps(reports, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
