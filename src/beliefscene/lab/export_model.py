"""``beliefscene lab export-model``: a run exported as the package's shipped default model (``resources/model/``).

    beliefscene lab export-model RUN [--out FOLDER]

Writes ``config.json``, ``model.pt`` (best checkpoint, float16 weights) and ``prior.npz``; the
config's ``data`` names the command that made the training data. The shipped model (the ``search``
architecture, about 8 minutes on 2 cores):

    beliefscene generate procedural --buildings 3000 --samples-per-building 1 --seed 1 --out D
    beliefscene train --data D --out R --epochs 8 --seed 0
    beliefscene lab choose-prior-share R --data D --shares 0 0.05 0.1 0.15 0.2 0.3 --write
    beliefscene lab export-model R

``choose-prior-share`` picks the share of the class prior in the search distributions on D's
validation split (0.1 for the shipped model: ``benchmarks/results/prior_share.json``).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path

import torch

from beliefscene.lab.common import LabParser, resource_path
from beliefscene.learning.checkpoints import load_checkpoint
from beliefscene.learning.models import default_params


def export(run: Path, target: Path) -> None:
    """Write ``run``'s best checkpoint (float16), its prior and its config (the data as the command that
    made it) into ``target``."""
    state = load_checkpoint(run / "best.pt", require=("model", "epoch", "val_loss"))
    config = json.loads((run / "config.json").read_text("utf-8"))
    config["model_params"] = {**default_params(config["model"]), **config["model_params"]}
    data = json.loads((Path(config["data"]) / "meta.json").read_text("utf-8"))
    if data.get("source") == "procedural":
        plain = " --plain" if not data.get("realism", True) else ""
        config["data"] = (
            f"generate procedural --buildings {data['buildings_requested']} --seed {data['seed']}{plain} "
            f"--samples-per-building {data['summary']['graph_samples'] // data['summary']['buildings']}"
        )
    config["exported_from"] = {"run": str(run), "epoch": state["epoch"], "val_loss": state["val_loss"]}
    target.mkdir(parents=True, exist_ok=True)
    half = {k: (v.half() if v.is_floating_point() else v) for k, v in state["model"].items()}
    torch.save({"model": half, "epoch": state["epoch"], "val_loss": state["val_loss"]}, target / "model.pt")
    shutil.copy(run / "prior.npz", target / "prior.npz")
    (target / "config.json").write_text(json.dumps(config, indent=1) + "\n", "utf-8")
    size = sum(f.stat().st_size for f in target.iterdir()) / 1e6
    best = f"epoch {state['epoch']}, validation loss {state['val_loss']:.6f}"
    print(f"exported {run} ({best}) to {target}: {size:.1f} MB")


def main(argv: Sequence[str] | None = None) -> int:
    parser = LabParser("export-model", __doc__)
    parser.add_argument("run", type=Path, help="run folder written by `beliefscene train`")
    parser.add_argument("--out", type=Path, default=resource_path("model"), help="default: the shipped model folder")
    args = parser.parse_args(argv)
    export(args.run, args.out)
    return 0
