"""Loading trained runs and predicting heatmaps for scene graphs.

A run folder (``beliefscene train --out RUN``) or the model shipped in the package
(``resources/model/``: the same files, weights stored in float16) both load through
``load_run``. ``Predictor.predict_scene`` rasterises a scene's observed objects (``L''``), adds the
blind nodes to the counts (``O = observed + blind``) and returns ``L_hat`` ``[rooms, C, S, S]``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from beliefscene.errors import BeliefSceneError
from beliefscene.graph import GraphBatch, scene_to_batch
from beliefscene.models import build_model
from beliefscene.scene import SceneGraph

SHIPPED_MODEL = "resources/model"


@dataclass
class Predictor:
    """A trained model with its config and the class-prior baseline of its training data."""

    model: nn.Module
    config: dict[str, Any]
    prior: NDArray[np.float32]  # [C, S, S]
    uniform: NDArray[np.float32]  # [C] constant level of the uniform baseline
    source: str
    bfloat16: bool = False  # CPU autocast to bfloat16: about 2x faster where the CPU has AMX / AVX-512 BF16

    @property
    def grid(self) -> int:
        return int(self.config["grid"])

    @property
    def classes(self) -> tuple[str, ...]:
        return tuple(self.config["classes"])

    @torch.inference_mode()
    def predict_batch(self, batch: GraphBatch) -> torch.Tensor:
        """``L_hat`` ``[rooms, C, S, S]`` for a batch."""
        self.model.eval()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bfloat16):
            return self.model(batch).float()

    def predict_scene(self, scene: SceneGraph) -> NDArray[np.float32]:
        """``L_hat`` ``[rooms, C, S, S]`` for a (Belief) Scene Graph, rooms in scene order."""
        return self.predict_batch(scene_to_batch(scene, self.grid)).numpy()


def shipped_model_dir() -> Path:
    return Path(str(resources.files("beliefscene").joinpath(SHIPPED_MODEL)))


def load_run(run: str | Path | None, checkpoint: str = "best.pt", bfloat16: bool = False) -> Predictor:
    """Load a run folder (``None``: the model shipped in the package); ``bfloat16``: predict in bfloat16."""
    folder = shipped_model_dir() if run is None else Path(run)
    where = "the shipped model" if run is None else str(folder)
    if not (folder / "config.json").is_file():
        hint = "reinstall beliefscene" if run is None else "is it a run folder written by `beliefscene train`?"
        raise BeliefSceneError(f"no config.json ({hint})", where)
    config = json.loads((folder / "config.json").read_text("utf-8"))
    weights = folder / checkpoint
    if not weights.is_file():
        weights = folder / "model.pt"
    if not weights.is_file():
        raise BeliefSceneError(f"no {checkpoint} or model.pt checkpoint", where)
    try:
        state = torch.load(weights, map_location="cpu", weights_only=False)
    except Exception as error:  # a truncated or foreign file
        raise BeliefSceneError(f"cannot read checkpoint: {error}", weights) from None
    model = build_model(config["model"], **(config.get("model_params") or {}))
    model.load_state_dict({k: v.float() for k, v in state["model"].items()})
    model.eval()
    with np.load(folder / "prior.npz") as data:
        prior, uniform = data["prior"].astype(np.float32), data["uniform"].astype(np.float32)
    return Predictor(model=model, config=config, prior=prior, uniform=uniform, source=where, bfloat16=bfloat16)


def load_predictor(run: str | Path | None = None, bfloat16: bool = False) -> Predictor:
    """The predictor of a run folder, or of the shipped default model when ``run`` is None."""
    return load_run(run, bfloat16=bfloat16)
