"""``beliefscene predict``: complete a scene graph with heatmaps and placed blind nodes.

Outputs, beside each other: the completed BSG ``OUT.json`` (scene JSON with every blind node placed,
plus a top-level ``"heatmaps"`` naming the heatmap file) and ``OUT.heatmaps.npz`` with keys
``heatmaps`` (float16 ``[rooms, C, S, S]`` occupancy, rooms in the JSON's order), ``search`` (the
same shape: the search distributions, each class map summing to 1), ``room_ids``, ``classes`` and
``grid``. See ``docs/composition.md``.
"""

from __future__ import annotations

import argparse
import json
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition import OntologyLike, compose_scene, count_placed, propose_blind_nodes
from beliefscene.dsg_write import is_dsg_file, writes_dsg
from beliefscene.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.files import atomic_savez, atomic_write_text
from beliefscene.scene import SceneGraph
from beliefscene.scene_io import load_scene, scene_to_dict

HEATMAP_SUFFIX = ".heatmaps.npz"

PROPOSE_MODES: dict[str, str] = {
    "auto": "only when the scene has no blind nodes",
    "always": "add proposals to the scene's blind nodes",
    "never": "complete only the blind nodes the scene has",
}
"""When ``complete_scene`` proposes blind nodes from the ontology (``--propose``)."""


class PredictorLike(Protocol):
    """What ``predict`` needs of ``beliefscene.inference.Predictor``."""

    @property
    def grid(self) -> int: ...

    @property
    def classes(self) -> tuple[str, ...]: ...

    def predict_scene(self, scene: SceneGraph) -> NDArray[np.floating]: ...


def predict_maps(predictor: PredictorLike, scene: SceneGraph) -> tuple[NDArray[np.float32], NDArray[np.float32] | None]:
    """Occupancy and search maps ``[rooms, C, S, S]``; the search maps are None for a predictor
    without ``predict_scene_outputs`` (composition then ranks cells by the occupancy maps)."""
    both = getattr(predictor, "predict_scene_outputs", None)
    if both is None:
        return np.asarray(predictor.predict_scene(scene), np.float32), None
    occupancy, search = both(scene)
    return np.asarray(occupancy, np.float32), np.asarray(search, np.float32)


@dataclass(frozen=True)
class Completion:
    """The result of ``complete_scene``: the scene given to the model (with any proposals), the
    completed BSG and the predicted occupancy and search maps ``[rooms, C, S, S]``."""

    input: SceneGraph
    completed: SceneGraph
    heatmaps: NDArray[np.float32]
    classes: tuple[str, ...]
    proposed: int
    search: NDArray[np.float32] | None = None


def _load_predictor(run: str | Path | None, bfloat16: bool = False) -> PredictorLike:
    from beliefscene.inference import load_run

    return load_run(run, bfloat16=bfloat16)


@lru_cache(maxsize=1)
def _default_ontology() -> OntologyLike:
    """The shipped ontology, read once per process (``live`` proposes in every version; 1-3 ms a read)."""
    from beliefscene.ontology import default_ontology

    return default_ontology()


def has_blind_nodes(scene: SceneGraph) -> bool:
    return any(room.blind for room in scene.rooms)


def complete_scene(
    scene: SceneGraph,
    predictor: PredictorLike | None = None,
    threshold: float | None = None,
    propose: str = "auto",
    ontology: OntologyLike | None = None,
    source: str | Path | None = None,
) -> Completion:
    """Propose blind nodes (``auto``: only when the scene has none; ``always``; ``never``), predict the
    heatmaps from the scene with its blind nodes, and place every blind node (``source``: the scene's
    file, named in warnings; ``predictor`` None: the shipped model)."""
    if propose not in PROPOSE_MODES:
        raise ValueError(f"propose must be {', '.join(PROPOSE_MODES)}, not {propose!r}")
    predictor = _load_predictor(None) if predictor is None else predictor
    before = sum(b.count for room in scene.rooms for b in room.blind)
    if propose == "always" or (propose == "auto" and not has_blind_nodes(scene)):
        scene = propose_blind_nodes(scene, ontology or _default_ontology(), predictor.classes)
    proposed = sum(b.count for room in scene.rooms for b in room.blind) - before
    heatmaps, search = predict_maps(predictor, scene)
    expected = (len(scene.rooms), len(predictor.classes), predictor.grid, predictor.grid)
    if heatmaps.shape != expected or (search is not None and search.shape != expected):
        raise BeliefSceneError(f"predictor returned heatmaps of shape {heatmaps.shape}, expected {expected}")
    completed = compose_scene(scene, heatmaps, threshold, predictor.classes, source, search=search)
    return Completion(scene, completed, heatmaps, tuple(predictor.classes), proposed, search)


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
) -> None:
    """Write the compact heatmap file atomically (float16 ``[rooms, C, S, S]``, compressed; the search
    maps under ``search`` when given)."""
    extra = {} if search is None else {"search": np.asarray(search, np.float16)}
    atomic_savez(
        path,
        **extra,
        heatmaps=np.asarray(heatmaps, np.float16),
        room_ids=np.asarray(list(room_ids), dtype=str),
        classes=np.asarray(list(classes), dtype=str),
        grid=np.int64(heatmaps.shape[-1]),
    )


def load_heatmaps(path: str | Path) -> tuple[NDArray[np.float32], tuple[str, ...], tuple[str, ...]]:
    """Read a heatmap file: heatmaps ``[rooms, C, S, S]`` (float32), room ids, class names."""
    with np.load(path, allow_pickle=False) as data:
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


def write_completion(completion: Completion, out: str | Path) -> tuple[Path, Path]:
    """Write ``OUT.json`` and ``OUT.heatmaps.npz``; the heatmaps go first so the JSON never names a missing file."""
    out = Path(out)
    npz = heatmaps_path(out)
    room_ids = [room.id for room in completion.completed.rooms]
    save_heatmaps(npz, completion.heatmaps, room_ids, completion.classes, completion.search)
    atomic_write_text(out, json.dumps(completed_to_dict(completion.completed, npz.name), indent=1) + "\n")
    return out, npz


def write_figures(completion: Completion, folder: str | Path, threshold: float | None = None) -> list[Path]:
    """Per-room composition PNGs, the completed floor plan PNG and the 3D scene graph HTML (a progress
    bar over the rooms: about a second per room)."""
    from tqdm import tqdm

    from beliefscene.figures.layout import plot_completed_floorplan, plot_room_composition
    from beliefscene.figures.scene3d import plot_scene3d

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    rooms = completion.completed.rooms
    for i, room in enumerate(tqdm(rooms, desc="figures", unit="room", disable=len(rooms) < 4)):
        path = folder / f"room_{_safe(room.id)}.png"
        plot_room_composition(room, completion.heatmaps[i], path, threshold=threshold, classes=completion.classes)
        paths.append(path)
    paths.append(plot_completed_floorplan(completion.completed, folder / "floorplan.png"))
    paths.append(plot_scene3d(completion.completed, completion.heatmaps, folder / "scene3d.html", completion.classes))
    return paths


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def cli_predict(args: argparse.Namespace) -> int:
    """``beliefscene predict [--run R] SCENE --out OUT.json [--figures DIR] [--threshold T] [--propose P] [--bf16]``."""
    issues = Issues()
    graph = None  # the input spark_dsg graph, kept to write a completed graph (issue 11)
    if is_dsg_file(args.scene):
        from beliefscene.dsg_write import load_graph
        from beliefscene.sources.dsg import from_dsg

        graph = load_graph(args.scene)
        scene = from_dsg(graph, Path(args.scene).stem, args.scene, issues)
    else:
        scene = load_scene(args.scene, issues)
    mapped = 0
    if not getattr(args, "strict_labels", False):  # open vocabulary (issue 10): unknown labels mapped by meaning
        from beliefscene.vocabulary import report_lines, resolve_labels

        scene, matches = resolve_labels(scene, source=args.scene)
        mapped = len(matches)
        for line in report_lines(matches):
            print(line)
    if issues.unknown_labels and not mapped:
        warnings.warn(f"{args.scene}: {issues.unknown_labels_line()}", BeliefSceneWarning, stacklevel=2)
    predictor = _load_predictor(args.run, args.bf16)
    completion = complete_scene(scene, predictor, args.threshold, args.propose, source=args.scene)
    if not has_blind_nodes(completion.input):
        warnings.warn(f"{args.scene}: the scene has no blind nodes: nothing to place", BeliefSceneWarning, stacklevel=2)
    if writes_dsg(args.out, args.scene):  # a completed spark_dsg graph (docs/dsg.md) instead of scene JSON
        from beliefscene.dsg_write import write_dsg_completion

        out, npz = write_dsg_completion(completion, args.out, graph)
    else:
        out, npz = write_completion(completion, args.out)
    placed, unplaced = count_placed(completion.completed)
    rooms = len(completion.completed.rooms)
    proposed = f" ({completion.proposed} proposed)" if completion.proposed else ""
    print(f"completed {rooms} rooms: placed {placed} blind nodes{proposed}, {unplaced} left unplaced")
    print(f"{'graph' if writes_dsg(args.out, args.scene) else 'scene'} -> {out}\nheatmaps -> {npz}")
    if args.figures:
        figures = write_figures(completion, args.figures, args.threshold)
        print(f"figures -> {args.figures} ({len(figures)} files)")
    return 0
