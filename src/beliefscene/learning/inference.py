"""Loading trained runs and predicting heatmaps for scene graphs.

A run folder (``beliefscene train --out RUN``) or the model shipped in the package
(``resources/model/``: the same files, weights stored in float16) both load through
``load_run``. ``Predictor.predict_scene`` rasterises a scene's observed objects (``L''``), adds the
blind nodes to the counts (``O = observed + blind``) and returns ``L_hat`` ``[rooms, C, S, S]``.
"""

from __future__ import annotations

import ctypes
import functools
import platform
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.scene import SceneGraph
from beliefscene.io.scene_json import check_cells
from beliefscene.learning.batch import GraphBatch, scene_to_batch
from beliefscene.learning.checkpoints import load_checkpoint
from beliefscene.learning.models import CECI, PARAMS_ADDED_LATER, ModelOutput, build_model, normalised_maps
from beliefscene.learning.run import (
    CONFIG,
    SEARCH_PRIOR_SHARE,
    SHIPPED_WEIGHTS,
    RunFolder,
    read_config,
    read_prior,
    shipped_model_dir,
)

ROOM_CHUNK = 256
"""Rooms decoded at a time by ``Predictor.predict_scene_search`` (its peak beyond the GCN's input is about
``ROOM_CHUNK`` x 12 x C x S x S floats: 110 MB at 35 classes on 16 x 16 cells)."""

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)


@functools.cache
def keep_freed_memory(trim_mb: int = 64, mmap_mb: int = 16) -> bool:
    """Ask glibc to serve blocks under ``mmap_mb`` from its heap and to keep up to ``trim_mb`` of
    freed memory (MB), instead of handing each forward pass's tensors back to the OS and faulting
    their pages in again on the next: about 3 ms of a 50-room forward pass on one core, and a steady
    latency in live mode. Once per process (``load_run`` calls it); False on other C libraries."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    libc = ctypes.CDLL(None)
    return bool(libc.mallopt(_M_MMAP_THRESHOLD, mmap_mb << 20) and libc.mallopt(_M_TRIM_THRESHOLD, trim_mb << 20))


@dataclass
class Predictor:
    """A trained model with its config and the class-prior baseline of its training data."""

    model: nn.Module
    config: dict[str, Any]
    prior: NDArray[np.float32]  # [C, S, S]
    uniform: NDArray[np.float32]  # [C] constant level of the uniform baseline
    source: str
    bfloat16: bool = False  # CPU autocast to bfloat16: about 2x faster where the CPU has AMX / AVX-512 BF16
    _search_prior: NDArray[np.float32] | None = field(default=None, init=False, repr=False)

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

    @property
    def search_prior_share(self) -> float:
        """Share of the class prior map in the search distributions (the run config's, default 0)."""
        return float(self.config.get(SEARCH_PRIOR_SHARE, 0.0))

    @torch.inference_mode()
    def predict_outputs(self, batch: GraphBatch) -> ModelOutput:
        """Occupancy ``L_hat`` and the search distributions, each ``[rooms, C, S, S]``, for a batch.

        The search distributions are the model's mixed with the class prior map,
        ``(1 - a) q + a prior_c / sum(prior_c)`` with ``a = search_prior_share``: the training data's
        usual places (pictures on walls) under the network's room-specific guess."""
        self.model.eval()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bfloat16):
            occupancy, search = self.model(batch, with_search=True)
        search = search.float()
        share = self.search_prior_share
        if share > 0.0:
            search = torch.lerp(search, torch.from_numpy(self.search_prior()), share)
        return ModelOutput(occupancy.float(), search)

    @torch.inference_mode()
    def predict_scene_search(
        self, scene: SceneGraph, columns: Sequence[int], chunk: int = ROOM_CHUNK
    ) -> NDArray[np.float32]:
        """The search maps of the classes ``columns`` ``[rooms, k, S, S]`` for a (Belief) Scene Graph: those
        of ``predict_scene_outputs``, the rooms decoded ``chunk`` at a time (``CECI.predict_search``), so the
        memory beyond the graph's input grows with ``k``, not with all C classes."""
        check_cells(scene, self.grid)
        batch, model = scene_to_batch(scene, self.grid), self.model
        assert isinstance(model, CECI)  # every registered model is one
        model.eval()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bfloat16):
            search = model.predict_search(batch, columns, chunk).float()
        share = self.search_prior_share
        if share > 0.0:
            search = torch.lerp(search, torch.from_numpy(self.search_prior()[list(columns)]), share)
        return search.numpy()

    def search_prior(self) -> NDArray[np.float32]:
        """``[C, S, S]``: the class prior map normalised per class (a class the training data never
        showed: even over the cells)."""
        if self._search_prior is None:
            self._search_prior = normalised_maps(torch.from_numpy(self.prior)[None])[0].numpy()
        return self._search_prior

    def predict_scene(self, scene: SceneGraph) -> NDArray[np.float32]:
        """``L_hat`` ``[rooms, C, S, S]`` for a (Belief) Scene Graph, rooms in scene order."""
        check_cells(scene, self.grid)
        return self.predict_batch(scene_to_batch(scene, self.grid)).numpy()

    def predict_scene_outputs(self, scene: SceneGraph) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Occupancy and search maps ``[rooms, C, S, S]`` for a (Belief) Scene Graph, rooms in scene order."""
        check_cells(scene, self.grid)
        occupancy, search = self.predict_outputs(scene_to_batch(scene, self.grid))
        return occupancy.numpy(), search.numpy()


def _build(config: dict[str, Any], path: Path) -> nn.Module:
    """The model ``config`` describes; BeliefSceneError naming ``path`` when it cannot be built."""
    try:
        return build_model(config["model"], **{**PARAMS_ADDED_LATER, **(config.get("model_params") or {})})
    except BeliefSceneError as error:
        if error.path is not None:
            raise
        raise BeliefSceneError(str(error), path) from None
    except (TypeError, ValueError) as error:
        raise BeliefSceneError(f"cannot build model {config['model']!r} from 'model_params': {error}", path) from None


def _load_weights(model: nn.Module, weights: dict[str, torch.Tensor], path: Path) -> None:
    """Load a state dict, or one line saying how it does not fit (e.g. a run of another grid or class set)."""
    expected = model.state_dict()
    hint = "the weights do not fit the model of config.json"
    missing = [k for k in expected if k not in weights]
    unexpected = [k for k in weights if k not in expected]
    if missing or unexpected:
        named = [("missing", missing), ("unexpected", unexpected)]
        parts = [f"{len(keys)} {what} (first: {keys[0]})" for what, keys in named if keys]
        raise BeliefSceneError(f"{hint} (another model?): parameters {'; '.join(parts)}", path)
    mismatched = [
        (k, list(v.shape), list(expected[k].shape)) for k, v in weights.items() if v.shape != expected[k].shape
    ]
    if mismatched:
        key, got, want = mismatched[0]
        more = f" (and {len(mismatched) - 1} more)" if len(mismatched) > 1 else ""
        raise BeliefSceneError(f"{hint} (another grid or class set?): {key} has shape {got} in the checkpoint, "
                               f"{want} in the model{more}", path)  # fmt: skip
    try:
        model.load_state_dict({k: v.float() for k, v in weights.items()})
    except RuntimeError as error:
        first = next((line.strip() for line in str(error).splitlines() if line.strip()), "")
        raise BeliefSceneError(f"{hint}: {first}", path) from None


def load_run(run: str | Path | None, checkpoint: str = "best.pt", bfloat16: bool = False) -> Predictor:
    """Load a run folder (``None``: the model shipped in the package); ``bfloat16``: predict in bfloat16.

    Reading runs no code of the files (checkpoints load ``weights_only``); a damaged run folder, or one
    whose files disagree, is one BeliefSceneError naming the file."""
    keep_freed_memory()
    folder = RunFolder(shipped_model_dir() if run is None else Path(run))
    where = "the shipped model" if run is None else str(folder.path)
    if not folder.config.is_file():
        hint = "reinstall beliefscene" if run is None else "is it a run folder written by `beliefscene train`?"
        raise BeliefSceneError(f"no {CONFIG} ({hint})", where)
    config = read_config(folder.config)
    weights = folder.weights(checkpoint)
    if weights is None:
        raise BeliefSceneError(f"no {checkpoint} or {SHIPPED_WEIGHTS} checkpoint", where)
    state = load_checkpoint(weights, "cpu")
    model = _build(config, folder.config)
    _load_weights(model, state["model"], weights)
    model.eval()
    prior, uniform = read_prior(folder.prior, len(config["classes"]), int(config["grid"]))
    return Predictor(model=model, config=config, prior=prior, uniform=uniform, source=where, bfloat16=bfloat16)
