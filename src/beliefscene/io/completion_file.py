"""Completion files: the completed BSG (scene JSON or a Spark-DSG graph) and its heatmap file beside it.

``OUT.json`` is scene JSON with every blind node placed, plus a top-level ``"heatmaps"`` naming the
heatmap file; ``OUT.heatmaps.npz`` holds ``heatmaps`` (float16 ``[rooms, C, S, S]`` occupancy, rooms
in the JSON's order), ``search`` (the same shape: the search distributions, each class map summing
to 1), ``presence`` (float32 ``[rooms, C]``: P(at least one unseen instance of the class is in the room),
what a robot-side planner reads), ``room_ids``, ``classes`` and ``grid``. See ``docs/composition.md``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.completion import Completion
from beliefscene.core.files import atomic_savez, atomic_write_text, check_input_file
from beliefscene.core.scene import SceneGraph
from beliefscene.io.kinds import DSG_SUFFIX
from beliefscene.io.scene_json import scene_to_dict

HEATMAP_SUFFIX = ".heatmaps.npz"


def heatmaps_path(out: str | Path) -> Path:
    """``OUT.json`` -> ``OUT.heatmaps.npz`` (same folder, same stem)."""
    out = Path(out)
    return out.with_name(out.stem + HEATMAP_SUFFIX)


def save_heatmaps(
    path: str | Path,
    heatmaps: NDArray[np.floating],
    room_ids: Sequence[str],
    classes: Sequence[str],
    search: NDArray[np.floating] | None = None,
    presence: NDArray[np.floating] | None = None,
) -> None:
    """Write the compact heatmap file atomically (float16 ``[rooms, C, S, S]``, compressed; the search
    maps under ``search`` and the presence probabilities ``[rooms, C]`` under ``presence`` when given)."""
    extra = {} if search is None else {"search": np.asarray(search, np.float16)}
    if presence is not None:
        extra["presence"] = np.asarray(presence, np.float32)
    atomic_savez(
        path,
        **extra,
        heatmaps=np.asarray(heatmaps, np.float16),
        room_ids=np.asarray(list(room_ids), dtype=str),
        classes=np.asarray(list(classes), dtype=str),
        grid=np.int64(heatmaps.shape[-1]),
    )


def load_heatmaps(path: str | Path) -> tuple[NDArray[np.float32], tuple[str, ...], tuple[str, ...]]:
    """Read a heatmap file: heatmaps ``[rooms, C, S, S]`` (float32), room ids, class names (a regular file
    of at most ``MAX_INPUT_BYTES`` only)."""
    with np.load(check_input_file(path, "heatmap .npz"), allow_pickle=False) as data:
        return (
            np.asarray(data["heatmaps"], np.float32),
            tuple(str(r) for r in data["room_ids"]),
            tuple(str(c) for c in data["classes"]),
        )


def completed_to_dict(completed: SceneGraph, heatmap_file: str) -> dict[str, Any]:
    """Scene JSON of the completed BSG with the top-level ``"heatmaps"`` file name (relative to the JSON)."""
    data = scene_to_dict(completed)
    data["heatmaps"] = heatmap_file
    return data


def _save_completion_heatmaps(completion: Completion, out: str | Path) -> Path:
    npz = heatmaps_path(out)
    room_ids = [room.id for room in completion.completed.rooms]
    save_heatmaps(npz, completion.heatmaps, room_ids, completion.classes, completion.search, completion.presence)
    return npz


def write_completion(completion: Completion, out: str | Path) -> tuple[Path, Path]:
    """Write ``OUT.json`` and ``OUT.heatmaps.npz``; the heatmaps go first so the JSON never names a missing file."""
    out = Path(out)
    npz = _save_completion_heatmaps(completion, out)
    atomic_write_text(out, json.dumps(completed_to_dict(completion.completed, npz.name), indent=1) + "\n")
    return out, npz


def write_dsg_completion(completion: Completion, out: str | Path, graph: Any | None = None) -> tuple[Path, Path]:
    """Write the completed graph to ``out`` and the heatmap file beside it (first): ``graph`` (the input,
    not changed) with the predicted objects, or, without one, the graph of the input scene (``scene_to_dsg``)."""
    from beliefscene.io.dsg_writer import add_predictions, save_dsg, scene_to_dsg

    npz = _save_completion_heatmaps(completion, out)
    if graph is None:
        completed, rooms = scene_to_dsg(completion.input)
    else:
        completed, rooms = graph.clone(), None
    add_predictions(completed, completion.completed, completion.maps, rooms)
    return save_dsg(completed, out), npz


def save_completion(completion: Completion, out: str | Path) -> tuple[Path, Path]:
    """Write a completion as ``predict --out`` does: ``OUT.json`` (scene JSON) or ``OUT.sparkdsg`` (a
    spark_dsg graph of the input scene with the predicted objects), and ``OUT.heatmaps.npz`` beside it."""
    if Path(out).suffix.lower() == DSG_SUFFIX:
        return write_dsg_completion(completion, out)
    return write_completion(completion, out)
