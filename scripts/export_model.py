"""Export a run as the package's shipped default model (``src/beliefscene/resources/model/``).

    python scripts/export_model.py RUN [TARGET]

Writes ``config.json``, ``model.pt`` (best checkpoint, float16 weights) and ``prior.npz``; the
config's ``data`` names the command that made the training data. The shipped model (the ``search``
architecture, about 8 minutes on 2 cores):

    beliefscene generate procedural --buildings 3000 --samples-per-building 1 --seed 1 --out D
    beliefscene train --data D --out R --epochs 8 --seed 0
    python scripts/choose_prior_share.py R --data D --shares 0 0.05 0.1 0.15 0.2 0.3 --write
    python scripts/export_model.py R

``choose_prior_share.py`` picks the share of the class prior in the search distributions on D's
validation split (0.1 for the shipped model: ``benchmarks/results/prior_share.json``).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import torch

from beliefscene.learning.checkpoints import load_checkpoint
from beliefscene.learning.models import default_params

TARGET = Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "model"


def export(run: Path, target: Path = TARGET) -> None:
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


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    export(Path(sys.argv[1]), Path(sys.argv[2]) if len(sys.argv) == 3 else TARGET)
