"""Reading checkpoints (``best.pt``, ``last.pt``, the shipped ``model.pt``) without running code of the file.

Run folders are shared, so a checkpoint is untrusted input. ``load_checkpoint`` reads it with
``torch.load(weights_only=True)``: the unpickler builds only tensors, storages, dtypes and plain
containers and numbers, which is all ``train`` saves (the model's and Adam's state dicts, the epoch,
the loss history as lists of dicts of floats). No further globals are allow-listed. Any failure — a
truncated file, a damaged pickle, a global the file asks for, the wrong content — is one
BeliefSceneError naming the file.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

from beliefscene.core.errors import BeliefSceneError

LAST_KEYS = ("model", "optimizer", "epoch", "history", "best_val", "best_epoch")
"""The entries of ``last.pt`` (what ``train --resume`` needs); ``best.pt`` and ``model.pt`` have ``model``."""

_GLOBAL = re.compile(r"GLOBAL ([\w.]+)")  # torch names a refused global "GLOBAL posix.system" (builtins bare)
_DETAIL = ("WeightsUnpickler error:", "Unsupported", "Trying")


def _first_sentence(text: str) -> str:
    line = next((line.strip() for line in text.splitlines() if line.strip()), "")
    return line.split(". ")[0].rstrip(".")[:200]


def _reason(error: BaseException) -> str:
    """One line for why ``torch.load`` failed (its refusals are several paragraphs long)."""
    text = str(error)
    if match := _GLOBAL.search(text):
        name = match.group(1) if "." in match.group(1) else f"builtins.{match.group(1)}"
        return f"refused to load: the file asks to run '{name}' (a checkpoint holds only tensors and plain values)"
    if "Weights only load failed" in text:
        detail = next((line.strip() for line in text.splitlines() if line.strip().startswith(_DETAIL)), "")
        detail = _first_sentence(detail.removeprefix("WeightsUnpickler error:"))
        return "refused to load: the file holds more than tensors and plain values" + (f" ({detail})" if detail else "")
    detail = _first_sentence(text)
    cause = f"{type(error).__name__}: {detail}" if detail else type(error).__name__
    return f"cannot read checkpoint: damaged or not a PyTorch file ({cause})"


def load_checkpoint(
    path: str | Path, device: str | torch.device = "cpu", require: Sequence[str] = ("model",)
) -> dict[str, Any]:
    """The dict saved in a checkpoint, tensors on ``device``; it must hold ``require`` and a ``model``
    state dict of tensors. BeliefSceneError naming the file otherwise, and no code of the file runs."""
    path = Path(path)
    if not path.is_file():
        raise BeliefSceneError("checkpoint not found" if not path.exists() else "checkpoint is not a file", path)
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except Exception as error:  # truncated, not a checkpoint, a refused global: all one line
        raise BeliefSceneError(_reason(error), path) from None
    if not isinstance(state, dict):
        raise BeliefSceneError(f"not a beliefscene checkpoint: it holds a {type(state).__name__}, not a dict", path)
    missing = [key for key in require if key not in state]
    if missing:
        entries = "entry" if len(missing) == 1 else "entries"
        raise BeliefSceneError(f"not a beliefscene checkpoint: no {', '.join(map(repr, missing))} {entries}", path)
    model = state.get("model", {})
    if not (
        isinstance(model, Mapping)
        and all(isinstance(key, str) and isinstance(value, torch.Tensor) for key, value in model.items())
    ):
        raise BeliefSceneError("not a beliefscene checkpoint: 'model' is not a state dict of tensors", path)
    return state
