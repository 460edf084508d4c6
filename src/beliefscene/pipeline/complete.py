"""Complete a scene graph: propose blind nodes, predict the heatmaps and place every blind node.

``complete_scene`` works on a SceneGraph, ``complete_dsg`` on a spark_dsg graph in memory (Hydra);
``write_figures`` draws a completion. The files a completion is written to: ``io.completion_file``.
See ``docs/composition.md``.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.compose import compose_scene
from beliefscene.composition.presence import OntologyLike
from beliefscene.composition.proposals import propose_blind_nodes
from beliefscene.core.completion import Completion, Maps
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.core.scene import SceneGraph
from beliefscene.ontology.presence import room_presence

PROPOSE_MODES: dict[str, str] = {
    "auto": "only when the scene has no blind nodes",
    "always": "add proposals to the scene's blind nodes",
    "never": "complete only the blind nodes the scene has",
}
"""When ``complete_scene`` proposes blind nodes from the ontology (``--propose``)."""


class PredictorLike(Protocol):
    """What ``predict`` needs of ``beliefscene.learning.inference.Predictor``."""

    @property
    def grid(self) -> int: ...

    @property
    def classes(self) -> tuple[str, ...]: ...

    def predict_scene(self, scene: SceneGraph) -> NDArray[np.floating]: ...


def predict_maps(predictor: PredictorLike, scene: SceneGraph) -> Maps:
    """Occupancy and search maps ``[rooms, C, S, S]``; the search maps are None for a predictor
    without ``predict_scene_outputs`` (composition then ranks cells by the occupancy maps)."""
    classes = tuple(predictor.classes)
    both = getattr(predictor, "predict_scene_outputs", None)
    if both is None:
        return Maps(classes, np.asarray(predictor.predict_scene(scene), np.float32))
    occupancy, search = both(scene)
    return Maps(classes, np.asarray(occupancy, np.float32), np.asarray(search, np.float32))


def _load_predictor(run: str | Path | None, bfloat16: bool = False) -> PredictorLike:
    from beliefscene.learning.inference import load_run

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
    propose: str = "auto",
    ontology: OntologyLike | None = None,
    source: str | Path | None = None,
    open_vocabulary: bool = True,
) -> Completion:
    """Map unknown labels by meaning (``open_vocabulary``; ``ontology.resolve.resolve_labels``), propose
    blind nodes (``auto``: only when the scene has none; ``always``; ``never``), predict the heatmaps from
    the scene with its blind nodes, place every blind node, and state every room's presence probabilities
    (``source``: the scene's file, named in warnings; ``predictor`` / ``ontology`` None: the shipped ones).
    The command line, the Python API, ``complete_dsg`` and ``live`` all come here, so one graph gets one
    answer."""
    if propose not in PROPOSE_MODES:
        raise ValueError(f"propose must be {', '.join(PROPOSE_MODES)}, not {propose!r}")
    report: tuple[str, ...] = ()
    if open_vocabulary:
        from beliefscene.ontology.resolve import report_lines, resolve_labels

        scene, matches = resolve_labels(scene, source=source)
        report = tuple(report_lines(matches))
    predictor = _load_predictor(None) if predictor is None else predictor
    before = sum(b.count for room in scene.rooms for b in room.blind)
    ontology = ontology or _default_ontology()
    if propose == "always" or (propose == "auto" and not has_blind_nodes(scene)):
        scene = propose_blind_nodes(scene, ontology, predictor.classes)
    proposed = sum(b.count for room in scene.rooms for b in room.blind) - before
    maps = predict_maps(predictor, scene)
    heatmaps = np.asarray(maps.occupancy, np.float32)
    search = None if maps.search is None else np.asarray(maps.search, np.float32)
    expected = (len(scene.rooms), len(predictor.classes), predictor.grid, predictor.grid)
    if heatmaps.shape != expected or (search is not None and search.shape != expected):
        raise BeliefSceneError(f"predictor returned heatmaps of shape {heatmaps.shape}, expected {expected}")
    completed = compose_scene(scene, heatmaps, predictor.classes, source, search=search)
    presence = room_presence(scene, ontology, predictor.classes).astype(np.float32)
    return Completion(scene, completed, heatmaps, maps.classes, proposed, search, report, presence)


def complete_dsg(
    graph: Any,
    predictor: PredictorLike | None = None,
    propose: str = "auto",
    name: str = "dsg",
    source: str | Path = "<dsg>",
    issues: Issues | None = None,
) -> tuple[Any, Completion]:
    """Complete a ``spark_dsg`` graph: a copy of it with the predicted objects added, and the
    completion (``complete_scene``; ``predictor`` None: the shipped model). The input graph is not
    changed. Rooms and objects are read as ``io.dsg.from_dsg`` reads them."""
    from beliefscene.io.dsg import from_dsg
    from beliefscene.io.dsg_writer import add_predictions

    scene = from_dsg(graph, name, source, issues)
    completion = complete_scene(scene, predictor, propose, source=source)
    completed = graph.clone()
    add_predictions(completed, completion.completed, completion.maps)
    return completed, completion


FIGURES_LIMIT = 50
"""Most rooms ``write_figures`` draws a composition figure for (about 0.3 s a room); a larger building
gets its floor plan and 3D view only (``predict --figures-limit`` raises it)."""

_NAME_CHARS = 80
"""Characters of a room id kept in its figure's file name."""


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]


def figure_names(room_ids: Sequence[str]) -> list[str]:
    """One distinct file name per room: ``room_ID.png`` with ID kept to ASCII letters, digits and
    ``-_.`` (at most ``_NAME_CHARS``); an id that this changed, or whose name is taken (also ignoring
    case, for case-insensitive file systems), gets ``-HASH`` (8 hex digits of SHA-256) appended."""
    names: list[str] = []
    used: set[str] = set()
    for room_id in room_ids:
        safe = "".join(ch if (ch.isascii() and ch.isalnum()) or ch in "-_." else "_" for ch in room_id)[:_NAME_CHARS]
        name = f"room_{safe}.png"
        if safe != room_id or name.lower() in used:
            name = f"room_{safe}-{_digest(room_id)}.png"
        while name.lower() in used:  # the same id twice, or an id made to look like another's name
            name = f"room_{safe}-{_digest(name)}.png"
        used.add(name.lower())
        names.append(name)
    return names


def write_figures(
    completion: Completion, folder: str | Path, threshold: float | None = None, limit: int = FIGURES_LIMIT
) -> list[Path]:
    """Per-room composition PNGs (``figure_names``), the completed floor plan PNG and the 3D scene graph
    HTML, each written atomically (a progress bar over the rooms: about 0.3 s a room,
    ``benchmarks/bench_figures.py``). Above ``limit`` rooms, the per-room figures are left out with one
    warning."""
    from tqdm import tqdm

    from beliefscene.figures.layout import plot_completed_floorplan, plot_room_composition
    from beliefscene.figures.scene3d import plot_scene3d

    folder = Path(folder)
    paths = []
    rooms = completion.completed.rooms
    if len(rooms) > limit:
        message = (f"{folder}: {len(rooms)} rooms, more than the figure limit {limit}: only the floor plan and "
                   f"the 3D view are drawn (--figures-limit {len(rooms)} draws every room, 0.3 s a room)")  # fmt: skip
        warnings.warn(message, BeliefSceneWarning, stacklevel=2)
        rooms = ()
    names = figure_names([room.id for room in rooms])
    for i, room in enumerate(tqdm(rooms, desc="figures", unit="room", disable=len(rooms) < 4)):
        path = folder / names[i]
        plot_room_composition(room, completion.heatmaps[i], path, threshold=threshold, classes=completion.classes,
                              presence=None if completion.presence is None else completion.presence[i])  # fmt: skip
        paths.append(path)
    paths.append(plot_completed_floorplan(completion.completed, folder / "floorplan.png"))
    paths.append(plot_scene3d(completion.completed, completion.heatmaps, folder / "scene3d.html", completion.classes))
    return paths
