"""Training (``beliefscene train``): presets, run folder, checkpoints, early stopping, resume, DDP.

A run folder holds ``config.json`` (everything needed to rebuild the model), ``best.pt`` and
``last.pt`` (written atomically), ``history.csv`` / ``history.json`` (per-epoch losses),
``prior.npz`` (the class-prior baseline of the training split) and ``training_curve.png``.
Launched with ``torchrun --nproc_per_node=N``, the same command trains data-parallel (gloo on
CPU, NCCL on GPUs); only rank 0 writes files.
"""

from __future__ import annotations

import csv
import gc
import io
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch import nn
from tqdm import tqdm

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_save_figure, atomic_torch_save, atomic_write_text
from beliefscene.core.grid import DEFAULT_GRID, check_same_grid
from beliefscene.data.dataset import HeatmapDataset, load_dataset
from beliefscene.learning.batch import BatchBuilder
from beliefscene.learning.checkpoints import LAST_KEYS, load_checkpoint
from beliefscene.learning.models import (
    CECI,
    PARAMS_ADDED_LATER,
    SHIPPED_ARCHITECTURE,
    build_model,
    default_params,
    search_loss,
)
from beliefscene.learning.run import CONFIG, HISTORY_CSV, HISTORY_JSON, RunFolder, read_config

PRESETS: dict[str, dict[str, Any]] = {
    # the paper's recipe (Sec. IV-A): Adam, lr 1e-5, lr decay 1e-8 (read as weight decay), batch 12, 5000 epochs, MSE
    "paper": {"epochs": 5000, "batch_size": 12, "lr": 1e-5, "weight_decay": 1e-8, "patience": 200, "loss": "mse",
              "search_weight": 0.1},
    # minutes on a laptop CPU: larger steps and batches, cross-entropy, early stopping on validation
    "fast": {"epochs": 60, "batch_size": 32, "lr": 1e-3, "weight_decay": 1e-6, "patience": 10, "loss": "bce",
             "search_weight": 0.1},
}  # fmt: skip
"""Training recipes: every value of ``TrainConfig`` that is about how to train (not what)."""

DEFAULT_PRESET = "fast"
"""The recipe of ``beliefscene train`` without ``--preset`` and of ``TrainConfig``'s defaults."""
_DEFAULT = PRESETS[DEFAULT_PRESET]


@dataclass(frozen=True)
class TrainConfig:
    """What a run needs to be reproduced; saved as ``config.json``. The recipe fields default to the
    ``DEFAULT_PRESET``'s."""

    data: str
    """Dataset folder (absolute path in a config made by ``for_model``)."""
    model: str = SHIPPED_ARCHITECTURE
    """Registry name (``models.MODELS``)."""
    model_params: dict[str, Any] | None = None
    """Every size the model is built with (``train`` fills in the defaults of ``models.SIZES``)."""
    preset: str = DEFAULT_PRESET
    """Name of the recipe the following values came from (provenance; the values themselves rule)."""
    epochs: int = _DEFAULT["epochs"]
    """Maximum epochs."""
    batch_size: int = _DEFAULT["batch_size"]
    """Building samples per batch."""
    lr: float = _DEFAULT["lr"]
    """Adam learning rate."""
    weight_decay: float = _DEFAULT["weight_decay"]
    """Adam weight decay."""
    patience: int = _DEFAULT["patience"]
    """Stop after this many epochs without a better validation loss."""
    loss: str = _DEFAULT["loss"]
    """Occupancy loss (``LOSSES``: the paper's ``mse`` or ``bce``)."""
    search_weight: float = _DEFAULT["search_weight"]
    """Weight of ``models.search_loss`` (models with a search head)."""
    seed: int = 0
    """Seed of the initialisation and the batch order."""
    grid: int = DEFAULT_GRID
    """Heatmap cells per side (S), the dataset's."""
    classes: tuple[str, ...] = ()
    """The dataset's class names, in order."""
    init: str | None = None
    """A run whose weights start the training (fine-tuning; ``"shipped"``: the packaged model)."""

    @classmethod
    def for_model(
        cls,
        dataset: HeatmapDataset,
        model: str | None = None,
        preset: str | None = None,
        *,
        seed: int = 0,
        ontology: str | None = None,
        init: str | None = None,
        epochs: int | None = None,
        batch_size: int | None = None,
        lr: float | None = None,
        loss: str | None = None,
        search_weight: float | None = None,
    ) -> TrainConfig:
        """A new run of ``model`` on ``dataset`` (its absolute path, grid and classes): the recipe of ``preset``
        (None: ``DEFAULT_PRESET``), each recipe value given here replacing the preset's. The sizes are the
        model's (``models.SIZES``) with the dataset's classes and grid, and the ontology of ``ONTOLOGY_MODELS``
        (``ontology_params``); fine-tuning (``init``: a run folder or ``"shipped"``), the model and sizes of
        that run. ``model`` None: the shipped architecture, or ``init``'s model.

        Examples: ``TrainConfig.for_model(load_dataset("data"), "conv", epochs=8)``."""
        preset = DEFAULT_PRESET if preset is None else preset
        if preset not in PRESETS:
            raise BeliefSceneError(f"unknown preset {preset!r} (use {', '.join(PRESETS)})")
        given = {"epochs": epochs, "batch_size": batch_size, "lr": lr, "loss": loss, "search_weight": search_weight}
        recipe = {**PRESETS[preset], **{key: value for key, value in given.items() if value is not None}}
        if init is not None:
            model, params = init_model(init, model, dataset)
        else:
            model = model or SHIPPED_ARCHITECTURE
            params = {**default_params(model), "num_classes": len(dataset.classes), "grid": dataset.grid}
            if model in ONTOLOGY_MODELS:
                params.update(ontology_params(ontology, dataset))
        return cls(
            data=str(Path(dataset.path).resolve()),
            model=model,
            model_params=params,
            preset=preset,
            seed=seed,
            grid=dataset.grid,
            classes=dataset.classes,
            init=init if init in (None, "shipped") else str(Path(init).resolve()),
            **recipe,
        )


ONTOLOGY_MODELS = ("ont", "conv-ont")
"""Models built with the ontology matrix (``ontology_params``)."""


def _init_predictor(init: str) -> Any:
    from beliefscene.learning.inference import load_run

    return load_run(None if init == "shipped" else init)


def init_model(init: str, model: str | None, dataset: HeatmapDataset) -> tuple[str, dict[str, Any]]:
    """The architecture and sizes of the run ``init`` (``"shipped"``: the packaged model) whose weights
    start a fine-tuning; its grid and classes must be the dataset's, ``model`` (if given) its model."""
    config = _init_predictor(init).config
    if model is not None and model != config["model"]:
        raise BeliefSceneError(f"--model {model} differs from the model of --init ({config['model']})", init)
    if int(config["grid"]) != dataset.grid or tuple(config["classes"]) != dataset.classes:
        raise BeliefSceneError(
            f"--init has grid/classes ({config['grid']}, {len(config['classes'])}), the data "
            f"({dataset.grid}, {len(dataset.classes)}): regenerate the data with its grid",
            init,
        )
    return str(config["model"]), {**PARAMS_ADDED_LATER, **config["model_params"]}


def ontology_params(source: str | None, dataset: HeatmapDataset) -> dict[str, Any]:
    """Model parameters of BASE+ONT: the ontology matrix itself (so a run is self-contained).

    ``source`` is an ontology JSON file, ``None`` for the shipped default, or ``"data"`` for the
    data-driven reference (room-type/class co-occurrence of the dataset's training split).
    """
    from beliefscene.ontology import cooccurrence_ontology, default_ontology, load_ontology

    if source == "data":
        rooms = np.concatenate([np.asarray(dataset.building_rooms(int(b))) for b in
                                np.flatnonzero(dataset.arrays["building_split"] == 0)])  # fmt: skip
        names = dataset.meta["room_types"]
        types = [names[t] if t >= 0 else None for t in dataset.arrays["room_type"][rooms]]
        ontology = cooccurrence_ontology(types, dataset.arrays["room_counts"][rooms], classes=dataset.classes)
    else:
        ontology = default_ontology() if source is None else load_ontology(source)
    matrix = np.asarray(ontology.aligned(dataset.classes), np.float64)
    return {
        "ontology_rooms": list(ontology.rooms),
        "ontology_matrix": np.round(matrix, 4).tolist(),
        "ontology_source": source or "shipped",
    }


# ----------------------------------------------------------------------------- distributed helpers


def _world() -> tuple[int, int]:
    """(rank, world size); initialises the process group when launched by torchrun."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if torch.cuda.is_available() else "gloo")
    return (dist.get_rank(), world) if world > 1 else (0, 1)


def _mean_across(value: float, count: int, world: int) -> float:
    if world == 1:
        return value / max(count, 1)
    t = torch.tensor([value, float(count)], dtype=torch.float64)
    dist.all_reduce(t)
    return float(t[0] / t[1].clamp(min=1))


# ----------------------------------------------------------------------------- files of a run


def compute_prior(builder: BatchBuilder, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Class-prior heatmap ``[C, S, S]`` (mean target over the split's rooms) and uniform level ``[C]``."""
    total = None
    rooms = 0
    for chunk in np.array_split(samples, max(1, len(samples) // 64)):
        if len(chunk) == 0:
            continue
        targets = builder.build(chunk).targets
        total = targets.sum(0) if total is None else total + targets.sum(0)
        rooms += targets.shape[0]
    if total is None:
        raise BeliefSceneError("the training split is empty", builder.dataset.path)
    prior = (total / rooms).numpy()
    return prior, prior.mean(axis=(1, 2))


def plot_history(history: list[dict[str, float]], path: Path, loss: str = "mse") -> None:
    """Training and validation loss per epoch as a PNG (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    epochs = [h["epoch"] for h in history]
    ax.plot(epochs, [h["train_loss"] for h in history], label=f"train {loss}")
    ax.plot(epochs, [h["val_loss"] for h in history], label=f"validation {loss}")
    if loss != "mse":
        ax.plot(epochs, [h["val_mse"] for h in history], label="validation MSE", linestyle="--")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax.set_title("training curve")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)


def _write_history(history: list[dict[str, float]], run: Path) -> None:
    atomic_write_text(run / HISTORY_JSON, json.dumps(history, indent=1) + "\n")
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(history[0]))
    writer.writeheader()
    writer.writerows(history)
    atomic_write_text(run / HISTORY_CSV, text.getvalue())


# ----------------------------------------------------------------------------- the loop


LOSSES: dict[str, Callable[[torch.Tensor, torch.Tensor], torch.Tensor]] = {
    "mse": nn.functional.mse_loss,
    "bce": nn.functional.binary_cross_entropy,
}
"""Training losses on ``L_hat`` vs ``L``: the paper's MSE, or binary cross-entropy (the fast preset:
stronger gradients for the small probabilities of unseen objects; both are proper scoring rules, so
the maps stay calibrated). Early stopping uses the validation value of the training loss; the
validation MSE is recorded beside it."""


def has_search_head(model: nn.Module) -> bool:
    """Whether a model (or the model inside DDP) has the search output of ``ModelOutput``."""
    inner = model.module if isinstance(model, nn.parallel.DistributedDataParallel) else model
    return isinstance(inner, CECI) and inner.search_head


def _epoch_loss(
    model: nn.Module,
    builder: BatchBuilder,
    samples: np.ndarray,
    batch_size: int,
    device: torch.device,
    optimizer: torch.optim.Optimizer | None,
    loss_name: str = "mse",
    search_weight: float = 0.0,
) -> tuple[float, float, int]:
    """Sums over rooms of the training loss and of the MSE, and the number of rooms; trains when
    ``optimizer`` is given. Models with a search head add ``search_weight * search_loss``."""
    model.train(optimizer is not None)
    search = has_search_head(model)
    total, total_mse, rooms = 0.0, 0.0, 0
    for start in range(0, len(samples), batch_size):
        batch = builder.build(samples[start : start + batch_size])
        if optimizer is not None and batch.num_rooms < 2:
            continue  # batch norm needs two nodes
        batch = to_device(batch, device)
        with torch.set_grad_enabled(optimizer is not None):
            if search:
                prediction, search_maps = model(batch, with_search=True)
                loss = LOSSES[loss_name](prediction, batch.targets) + search_weight * search_loss(search_maps, batch)
            else:
                prediction = model(batch)
                loss = LOSSES[loss_name](prediction, batch.targets)
        if optimizer is not None:
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
        total += loss.item() * batch.num_rooms
        total_mse += nn.functional.mse_loss(prediction.detach(), batch.targets).item() * batch.num_rooms
        rooms += batch.num_rooms
    return total, total_mse, rooms


def to_device(batch: Any, device: torch.device) -> Any:
    """Move a GraphBatch's tensors to ``device`` (numpy fields stay)."""
    if device.type == "cpu":
        return batch
    fields = {k: v.to(device) for k, v in vars(batch).items() if isinstance(v, torch.Tensor)}
    return replace(batch, **fields)


def pick_device(name: str) -> torch.device:
    if name == "auto":
        if torch.cuda.is_available():
            local = int(os.environ.get("LOCAL_RANK", "0"))
            return torch.device(f"cuda:{local}")
        return torch.device("cpu")
    return torch.device(name)


def train(
    config: TrainConfig, run: Path, resume: bool = False, device: torch.device | None = None, quiet: bool = False
) -> dict[str, Any]:
    """Train a model as ``config`` says, writing the run folder; returns the final summary."""
    rank, world = _world()
    device = device or pick_device("auto")
    dataset = load_dataset(config.data)
    builder = BatchBuilder(dataset)
    train_samples = dataset.split_samples("train")
    val_samples = dataset.split_samples("val")
    if len(val_samples) == 0:
        val_samples = train_samples[: max(1, len(train_samples) // 10)]
    # a new run records every size it is built with; a resumed one was written by an earlier version
    # maybe, before some parameters existed (they keep the value runs then had)
    defaults = PARAMS_ADDED_LATER if resume else default_params(config.model)
    params = {**defaults, **(config.model_params or {})}
    config = replace(config, model_params=params)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    model = build_model(config.model, **params).to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    if resume and RunFolder(run).last.is_file():
        progress = _resumed(run, model, optimizer, device)
        rng = np.random.default_rng([config.seed, progress.start_epoch])
    else:
        progress = _Progress()
        _initialise(model, config, builder, train_samples, run if rank == 0 else None)
    if rank == 0:  # a resumed run's config may have changed (e.g. --epochs): keep config.json true
        RunFolder(run).write_config(asdict(config))
    net: nn.Module = model
    if world > 1:
        net = nn.parallel.DistributedDataParallel(model)
    shard = np.array_split(np.arange(len(train_samples)), world)[rank]
    bar = tqdm(range(progress.start_epoch, config.epochs), desc="training", unit="epoch", disable=quiet or rank != 0)
    for epoch in bar:
        started = time.perf_counter()
        order = train_samples[rng.permutation(len(train_samples))][shard]
        train_sum, _, train_rooms = _epoch_loss(
            net, builder, order, config.batch_size, device, optimizer, config.loss, config.search_weight
        )
        val_shard = np.array_split(val_samples, world)[rank]
        val_sum, val_mse_sum, val_rooms = _epoch_loss(
            model, builder, val_shard, 64, device, None, config.loss, config.search_weight
        )
        train_loss = _mean_across(train_sum, train_rooms, world)
        val_loss = _mean_across(val_sum, val_rooms, world)
        val_mse = _mean_across(val_mse_sum, val_rooms, world)
        improved = val_loss < progress.best_val
        if improved:
            progress.best_val, progress.best_epoch = val_loss, epoch
        progress.history.append(
            {
                "epoch": epoch,
                "train_loss": train_loss,
                "val_loss": val_loss,
                "val_mse": val_mse,
                "seconds": time.perf_counter() - started,
            }
        )
        if rank == 0:
            _save_epoch(run, model, optimizer, epoch, progress, improved, config)
        bar.set_postfix(train=f"{train_loss:.5f}", val=f"{val_loss:.5f}", best=progress.best_epoch)
        if epoch - progress.best_epoch >= config.patience:
            break
    if rank == 0 and progress.history:
        plot_history(progress.history, RunFolder(run).curve, config.loss)
    if world > 1:
        # the DDP wrapper (its reducer) must go before its process group: freed after it, on return, its
        # destructor could wait for the group forever (a rank hung at exit, seen under load)
        del net
        gc.collect()
        dist.barrier()
        dist.destroy_process_group()
    return {"epochs": len(progress.history), "best_epoch": progress.best_epoch, "best_val_loss": progress.best_val}


@dataclass
class _Progress:
    """Where a run stands: its history, best validation loss and epoch, and the next epoch."""

    history: list[dict[str, float]] = field(default_factory=list)
    best_val: float = math.inf
    best_epoch: int = -1
    start_epoch: int = 0


def _resumed(run: Path, model: nn.Module, optimizer: torch.optim.Optimizer, device: torch.device) -> _Progress:
    """Load ``last.pt`` of an interrupted run into ``model`` and ``optimizer``; where it stood."""
    state = load_checkpoint(RunFolder(run).last, device, require=LAST_KEYS)
    model.load_state_dict(state["model"])
    optimizer.load_state_dict(state["optimizer"])
    return _Progress(state["history"], state["best_val"], state["best_epoch"], state["epoch"] + 1)


def _initialise(
    model: nn.Module, config: TrainConfig, builder: BatchBuilder, samples: np.ndarray, run: Path | None
) -> None:
    """A new run's start: the weights of ``config.init`` (fine-tuning; same model, checked) or the
    training prior as the per-cell bias; the prior is written to ``run`` (rank 0 only)."""
    prior, uniform = compute_prior(builder, samples)
    if config.init is not None:
        model.load_state_dict(_init_predictor(config.init).model.state_dict())
    elif isinstance(model, CECI):
        model.init_from_prior(prior)
    if run is not None:
        RunFolder(run).write_prior(prior, uniform)


def _save_epoch(
    run: Path, model: nn.Module, optimizer: torch.optim.Optimizer, epoch: int, progress: _Progress, improved: bool,
    config: TrainConfig,
) -> None:  # fmt: skip
    """After ``epoch``: ``best.pt`` when it improved, ``last.pt`` (resumable), the history files and,
    now and then, the training curve. Every file is written atomically."""
    model_state, history = model.state_dict(), progress.history
    state = {"model": model_state, "optimizer": optimizer.state_dict(), "epoch": epoch, "history": history,
             "best_val": progress.best_val, "best_epoch": progress.best_epoch}  # fmt: skip
    if improved:
        atomic_torch_save(
            {"model": model_state, "epoch": epoch, "val_loss": history[-1]["val_loss"]}, RunFolder(run).best
        )
    atomic_torch_save(state, RunFolder(run).last)
    _write_history(history, run)
    if epoch % 10 == 0 or epoch == config.epochs - 1 or history[-1]["seconds"] > 2:
        plot_history(history, RunFolder(run).curve, config.loss)


RUN_FLAGS = ("model", "batch_size", "lr", "loss", "search_weight", "ontology", "init")
"""Flags whose value a resumed run takes from its config.json (given anyway, they are ignored, and said so)."""


def resume_config(
    run: Path, data: str | Path, epochs: int | None = None, flags: dict[str, Any] | None = None
) -> TrainConfig:
    """The config of an interrupted run: its config.json, with ``epochs`` (None: the run's) and ``data`` (a
    moved dataset; it must have the run's grid and classes) honoured; ``flags`` (``RUN_FLAGS`` name ->
    value given, None: not given) that differ from the run's are reported as ignored."""
    path = RunFolder(run).config
    if not path.is_file():
        raise BeliefSceneError(f"nothing to resume: no {CONFIG} in the run folder", run)
    saved = read_config(path)
    try:
        config = TrainConfig(**{**saved, "classes": tuple(saved["classes"])})
    except TypeError as error:
        raise BeliefSceneError(f"not a run config of this version: {error}", path) from None
    dataset = load_dataset(data)
    check_same_grid(
        (dataset.grid, dataset.classes),
        (config.grid, config.classes),
        ("dataset", "run"),
        data,
        "not the data this run was trained on",
    )
    ignored = [
        f"--{flag.replace('_', '-')}"
        for flag, value in (flags or {}).items()
        if value is not None and value != getattr(config, flag, None)
    ]
    if ignored:
        print(f"resuming {run}: {', '.join(ignored)} ignored, taken from its config.json (--epochs and --data apply)")
    return replace(config, data=str(Path(data).resolve()), epochs=config.epochs if epochs is None else epochs)
