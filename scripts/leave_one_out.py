"""In-domain check on real rooms: train on two Gibson buildings, evaluate on the third, for each.

    python scripts/leave_one_out.py --out runs/loo [--shared ../shared/data] [--model search]
        [--samples 256] [--epochs 60] [--seeds 0 1 2] [--init shipped]

For each of the three Stanford 3D Scene Graph buildings: ``beliefscene generate gibson`` on the
other two (``--samples`` BSG samples per building) and on the left-out one (``--test-samples``),
``beliefscene train`` (fast preset) on the two, from scratch or (``--init shipped``) fine-tuned from
the shipped model (trained on procedural data only), ``beliefscene evaluate --split all`` on the
left-out one. Prints model / prior / uniform per left-out building (mean over seeds) and writes
``summary.json``. Runs and datasets stay in ``--out``: a rerun reuses what is finished and resumes
what was interrupted. Skips cleanly when the shared data folder is absent.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.cli.main import main as cli

DEFAULT_SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
METRICS = ("search_cost", "search_over_half", "hit_at_10", "wasserstein_2d")


def _run(args: list[str]) -> None:
    """One ``beliefscene`` command in-process, its output kept quiet; raises on failure."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        status = cli(args)
    if status:
        raise SystemExit(f"beliefscene {' '.join(args)} failed ({status})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--shared", type=Path, default=DEFAULT_SHARED)
    parser.add_argument("--model", default=None, help="model to train (default: the shipped architecture)")
    parser.add_argument("--samples", type=int, default=256, help="BSG samples per training building")
    parser.add_argument("--test-samples", type=int, default=40, help="BSG samples of the left-out building")
    parser.add_argument("--epochs", type=int, default=None, help="maximum epochs (default: the fast preset's)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--init", default=None, help="fine-tune from this run, or 'shipped' (train --init)")
    args = parser.parse_args()
    files = sorted(args.shared.glob("gibson3dsg/3DSceneGraph_*.npz"))
    if len(files) < 2:
        print(f"skipped: fewer than two Gibson buildings under {args.shared}")
        return 0
    results: dict[str, dict[str, dict[str, list[float]]]] = {}
    for left_out in files:
        name = left_out.stem.replace("3DSceneGraph_", "")
        train_files = [str(f) for f in files if f != left_out]
        train_data, test_data = args.out / f"data-without-{name}", args.out / f"data-{name}"
        if not (train_data / "meta.json").is_file():
            _run(["generate", "gibson", *train_files, "--out", str(train_data),
                  "--samples-per-building", str(args.samples)])  # fmt: skip
        if not (test_data / "meta.json").is_file():
            _run(["generate", "gibson", str(left_out), "--out", str(test_data),
                  "--samples-per-building", str(args.test_samples)])  # fmt: skip
        per_method: dict[str, dict[str, list[float]]] = {}
        for seed in args.seeds:
            run = args.out / f"run-without-{name}-s{seed}"
            if not (run / "done").is_file():
                epochs = ["--epochs", str(args.epochs)] if args.epochs else []
                if (run / "last.pt").is_file():  # interrupted: continue
                    _run(["train", "--data", str(train_data), "--out", str(run), "--resume", *epochs])
                else:
                    model = ["--model", args.model] if args.model else []
                    init = ["--init", args.init] if args.init else []
                    _run(["train", "--data", str(train_data), "--out", str(run), "--seed", str(seed),
                          *model, *init, *epochs])  # fmt: skip
                (run / "done").write_text("ok\n")
            report_path = run / f"report-{name}.json"
            _run(["evaluate", "--run", str(run), "--data", str(test_data), "--split", "all",
                  "--out", str(report_path)])  # fmt: skip
            report: dict[str, Any] = json.loads(report_path.read_text())
            for method, values in report["methods"].items():
                for metric in METRICS:
                    per_method.setdefault(method, {}).setdefault(metric, []).append(values[metric]["mean"])
        results[name] = per_method
    head = f"{'left out':<14}{'method':<9}" + "".join(f"{m:>18}" for m in METRICS)
    lines = [head, "-" * len(head)]
    for name, per_method in results.items():
        for method, metrics in per_method.items():
            cells = "".join(f"{np.mean(v):>11.4f} ±{np.std(v):.3f}" for v in (metrics[m] for m in METRICS))
            lines.append(f"{name:<14}{method:<9}{cells}")
    print("\n".join(lines))
    (args.out / "summary.json").write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
