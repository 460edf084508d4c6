"""Checkpoints load without running code of the file; every damaged one is one error naming it."""

from __future__ import annotations

import math
import os
import shlex
from pathlib import Path
from typing import Any

import pytest
import torch

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_torch_save
from beliefscene.data.dataset import build_from_scenes
from beliefscene.learning.checkpoints import LAST_KEYS, load_checkpoint
from beliefscene.learning.train import TrainConfig, train
from scenes import house


class _Calls:
    """Pickles as a call of ``function(*args)``: what a crafted checkpoint uses to run code when loaded."""

    def __init__(self, function: Any, *args: Any):
        self.function, self.args = function, args

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return self.function, self.args


def crafted_checkpoint(path: Path, marker: Path, via: str = "exec", **entries: Any) -> Path:
    """A checkpoint shaped like ``last.pt`` whose model state, when unpickled, creates ``marker``."""
    if via == "exec":
        payload = _Calls(exec, f"open({str(marker)!r}, 'w').close()")
    else:
        payload = _Calls(os.system, f"touch {shlex.quote(str(marker))}")
    state = {"model": {"weight": payload}, "optimizer": {}, "epoch": 0, "history": [], "best_val": 1.0,
             "best_epoch": 0, **entries}  # fmt: skip
    torch.save(state, path)
    return path


@pytest.mark.parametrize(("via", "name"), [("exec", r"builtins\.exec"), ("system", r"(posix|nt)\.system")])
def test_crafted_checkpoint_runs_no_code(tmp_path: Path, via: str, name: str):
    marker = tmp_path / "pwned"
    path = crafted_checkpoint(tmp_path / "last.pt", marker, via)
    with pytest.raises(BeliefSceneError, match=rf"last\.pt: refused to load: the file asks to run '{name}'"):
        load_checkpoint(path)
    assert not marker.exists()
    torch.load(path, weights_only=False)  # the old way: the file does run code
    assert marker.exists()


def test_resume_from_a_crafted_last_pt_runs_no_code(tmp_path: Path):
    data = build_from_scenes(iter([house(f"h{i}") for i in range(4)]), tmp_path / "data", "test", workers=1)
    run = tmp_path / "run"
    run.mkdir()
    marker = tmp_path / "pwned"
    crafted_checkpoint(run / "last.pt", marker)
    params = {"num_classes": 35, "grid": 16, "hidden": 8, "dropout": 0.0}
    config = TrainConfig(data=str(data.path), model_params=params, epochs=2, classes=data.classes)
    with pytest.raises(BeliefSceneError, match=r"last\.pt: refused to load: the file asks to run 'builtins\.exec'"):
        train(config, run, resume=True, quiet=True)
    assert not marker.exists()


def test_what_train_saves_loads_with_weights_only(tmp_path: Path):
    """A ``last.pt`` as ``train`` writes it (model and Adam state, history, inf) needs no extra allow-listing."""
    model = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.BatchNorm1d(4))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-6)
    model(torch.randn(5, 3)).sum().backward()
    optimizer.step()
    history = [{"epoch": 0, "train_loss": 0.5, "val_loss": 0.25, "val_mse": 0.1, "seconds": 1.5}]
    state = {"model": model.state_dict(), "optimizer": optimizer.state_dict(), "epoch": 0, "history": history,
             "best_val": math.inf, "best_epoch": -1}  # fmt: skip
    path = atomic_torch_save(state, tmp_path / "last.pt")
    loaded = load_checkpoint(path, torch.device("cpu"), require=LAST_KEYS)
    assert set(loaded) == set(LAST_KEYS) and loaded["history"] == history and loaded["best_val"] == math.inf
    assert torch.equal(loaded["model"]["0.weight"], model.state_dict()["0.weight"])
    optimizer.load_state_dict(loaded["optimizer"])


NOT_OURS = "not a beliefscene checkpoint: "


def _good(tmp_path: Path) -> Path:
    return atomic_torch_save({"model": {"w": torch.ones(3)}, "epoch": 1}, tmp_path / "best.pt")


@pytest.mark.parametrize(
    ("damage", "problem"),
    [
        (lambda p: p.write_bytes(p.read_bytes()[:200]), r"cannot read checkpoint: damaged or not a PyTorch file"),
        (lambda p: p.write_bytes(b""), r"cannot read checkpoint: damaged or not a PyTorch file \(EOFError\)"),
        (lambda p: p.write_text("hello"), r"cannot read checkpoint: damaged or not a PyTorch file"),
        (lambda p: torch.save([1, 2], p), NOT_OURS + r"it holds a list, not a dict"),
        (lambda p: torch.save({"epoch": 1}, p), NOT_OURS + r"no 'model' entry"),
        (lambda p: torch.save({"model": {"w": 1.0}}, p), NOT_OURS + r"'model' is not a state dict of tensors"),
        (lambda p: torch.save({"model": [torch.ones(1)]}, p), NOT_OURS + r"'model' is not a state dict of tensors"),
    ],
    ids=["truncated", "empty", "text", "list", "no-model", "not-tensors", "model-list"],
)
def test_damaged_checkpoint_is_one_error_naming_the_file(tmp_path: Path, damage: Any, problem: str):
    path = _good(tmp_path)
    damage(path)
    with pytest.raises(BeliefSceneError, match=rf"best\.pt: {problem}") as caught:
        load_checkpoint(path)
    assert "\n" not in str(caught.value)


def test_checkpoint_must_hold_what_resume_needs(tmp_path: Path):
    with pytest.raises(BeliefSceneError, match=r"best\.pt: not a beliefscene checkpoint: no 'optimizer', 'history'"):
        load_checkpoint(_good(tmp_path), require=LAST_KEYS)


def test_missing_checkpoint(tmp_path: Path):
    with pytest.raises(BeliefSceneError, match=r"nothing\.pt: checkpoint not found"):
        load_checkpoint(tmp_path / "nothing.pt")
    with pytest.raises(BeliefSceneError, match=r"checkpoint is not a file"):
        load_checkpoint(tmp_path)
