"""The run folder: the one place that names its files and reads and writes them.

A run folder (``beliefscene train --out RUN``) holds ``config.json`` (everything needed to rebuild
the model), ``best.pt`` and ``last.pt`` (written atomically), ``history.csv`` / ``history.json``
(per-epoch losses), ``prior.npz`` (the class-prior baseline of the training split: ``prior``
``[C, S, S]`` and ``uniform`` ``[C]``) and ``training_curve.png``. The model shipped in the package
(``resources/model/``) is a run folder with ``model.pt`` (float16 weights) instead of the checkpoints.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_savez, atomic_write_text
from beliefscene.core.grid import grid_problem

CONFIG = "config.json"
PRIOR = "prior.npz"
BEST = "best.pt"
LAST = "last.pt"
SHIPPED_WEIGHTS = "model.pt"
HISTORY_JSON, HISTORY_CSV = "history.json", "history.csv"
CURVE = "training_curve.png"
SHIPPED_MODEL = "resources/model"
"""The shipped run folder inside the package."""


@dataclass(frozen=True)
class RunFolder:
    """The paths of one run folder's files."""

    path: Path

    @property
    def config(self) -> Path:
        return self.path / CONFIG

    @property
    def prior(self) -> Path:
        return self.path / PRIOR

    @property
    def best(self) -> Path:
        return self.path / BEST

    @property
    def last(self) -> Path:
        return self.path / LAST

    @property
    def curve(self) -> Path:
        return self.path / CURVE

    def weights(self, checkpoint: str = BEST) -> Path | None:
        """The weights to load: ``checkpoint``, else the shipped ``model.pt``, else None."""
        for name in (checkpoint, SHIPPED_WEIGHTS):
            if (self.path / name).is_file():
                return self.path / name
        return None

    def write_config(self, config: dict[str, Any]) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.config, json.dumps(config, indent=1) + "\n")

    def write_prior(self, prior: NDArray[np.floating], uniform: NDArray[np.floating]) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        atomic_savez(self.prior, prior=prior, uniform=uniform)


def shipped_model_dir() -> Path:
    """The run folder of the model shipped in the package."""
    return Path(str(resources.files("beliefscene").joinpath(SHIPPED_MODEL)))


SEARCH_PRIOR_SHARE = "search_prior_share"
"""Config key: the share of the class prior map mixed into the search distributions at prediction
(``Predictor.predict_outputs``; chosen on procedural validation data by ``beliefscene lab choose-prior-share``;
absent: 0)."""


def read_config(path: Path) -> dict[str, Any]:
    """A run's ``config.json``, checked for what loading needs (a model name, the grid, the classes)."""
    try:
        text = path.read_text("utf-8")
        config = json.loads(text)
    except json.JSONDecodeError as error:
        reason = "the file is empty" if not text.strip() else str(error)
        raise BeliefSceneError(f"not a run config: not valid JSON ({reason})", path) from None
    except RecursionError:
        raise BeliefSceneError("not a run config: not valid JSON (nested too deeply)", path) from None
    except (OSError, UnicodeError) as error:
        raise BeliefSceneError(f"not a run config: cannot read it ({error or type(error).__name__})", path) from None
    if not isinstance(config, dict):
        raise BeliefSceneError(f"not a run config: a JSON {type(config).__name__}, not an object", path)
    if not isinstance(config.get("model"), str):
        raise BeliefSceneError("not a run config: no 'model' entry (the name of the model)", path)
    if not isinstance(config.get("model_params") or {}, dict):
        raise BeliefSceneError("not a run config: 'model_params' is not an object", path)
    grid = config.get("grid")
    if (problem := grid_problem(grid)) is not None:
        raise BeliefSceneError(f"not a run config: 'grid' {problem}", path)
    classes = config.get("classes")
    if not isinstance(classes, list) or not all(isinstance(name, str) for name in classes):
        raise BeliefSceneError("not a run config: 'classes' is not a list of class names", path)
    share = config.get(SEARCH_PRIOR_SHARE, 0.0)
    if isinstance(share, bool) or not isinstance(share, int | float) or not 0.0 <= share < 1.0:
        problem = f"{SEARCH_PRIOR_SHARE!r} must be a number in [0, 1), got {share!r}"
        raise BeliefSceneError(f"not a run config: {problem}", path)
    return config


def read_prior(path: Path, classes: int, grid: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``prior`` ``[C, S, S]`` and ``uniform`` ``[C]`` from a run's ``prior.npz``, checked against its config."""
    if not path.is_file():
        raise BeliefSceneError("no prior.npz (the class-prior baseline `beliefscene train` writes)", path.parent)
    try:
        with np.load(path) as data:
            missing = [name for name in ("prior", "uniform") if name not in data.files]
            if missing:
                raise BeliefSceneError(f"not a run's prior: no {' or '.join(map(repr, missing))} array", path)
            prior, uniform = data["prior"].astype(np.float32), data["uniform"].astype(np.float32)
    except BeliefSceneError:
        raise
    except Exception as error:  # truncated, not an npz, pickled content: whatever numpy raises
        raise BeliefSceneError(f"damaged or not an .npz archive ({error or type(error).__name__})", path) from None
    count = classes or (prior.shape[0] if prior.ndim else 0)
    if prior.shape != (count, grid, grid) or uniform.shape != (count,):
        raise BeliefSceneError(f"prior has shape {list(prior.shape)} and uniform {list(uniform.shape)}, but "
                               f"config.json says {count} classes on a {grid} x {grid} grid", path)  # fmt: skip
    return prior, uniform
