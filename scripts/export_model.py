"""Export a run as the package's shipped default model (``src/beliefscene/resources/model/``).

    python scripts/export_model.py RUN [TARGET]

Writes ``config.json``, ``model.pt`` (best checkpoint, float16 weights) and ``prior.npz``.
The shipped model is the ``conv`` run of seed 0 of the README's results (about 6 minutes on 2 cores):

    python scripts/experiments.py --out runs/experiments --buildings 300 --seeds 0 1 2 \
        --variants conv base ont ont-data --epochs 12 --workers 2
    python scripts/export_model.py runs/experiments/conv-s0

which is the same as ``beliefscene generate procedural --buildings 300 --seed 0 --out D`` and
``beliefscene train --data D --out R --model conv --preset fast --epochs 12 --seed 0``.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import torch

TARGET = Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "model"


def export(run: Path, target: Path = TARGET) -> None:
    state = torch.load(run / "best.pt", map_location="cpu", weights_only=False)
    config = json.loads((run / "config.json").read_text("utf-8"))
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
