"""beliefscene: commonsense scene composition on Belief Scene Graphs.

The package is layered; a layer imports only the layers below it (``docs/design.md``)::

    cli/          the command line: parser (main), command handlers (commands), the demo
    pipeline/     use cases: complete a scene or a spark_dsg graph (complete), serve Hydra (live)
    figures/      floor plans, per-room compositions, 3D scene graphs, search plans
    navigation/   the building search: connectivity, travel in metres, the planner, its evaluation
    learning/     batches, models, the run folder, training, inference, metrics, evaluation
    ontology/     Omega: providers, their registry, the blend, building, quality, open vocabulary
    composition/  placing blind nodes, proposing them, search plans inside a room
    data/         heatmap datasets: format and building
    io/           file formats: scene JSON, Matterport3D, Gibson 3DSG, Spark-DSG, completion files
    procedural/   the procedural building generator
    core/         the data model, labels, errors, atomic files, the grid, heatmaps, hiding

The Python API (everything in ``__all__``; loaded on first use, so ``import beliefscene`` stays light)::

    from beliefscene import load_scene, load_run, complete_scene, save_completion
    scene = load_scene("house.json")            # scene JSON, .house, .npz, .sparkdsg / Spark-DSG JSON
    completion = complete_scene(scene, load_run(None))  # None: the shipped model (or a run folder)
    save_completion(completion, "completed.json")    # or "completed.sparkdsg"

    from beliefscene import complete_dsg, predicted_nodes   # spark_dsg graphs in memory (Hydra)
    completed_graph, completion = complete_dsg(graph)
    for node in predicted_nodes(completed_graph): ...

    from beliefscene import plan_search     # find an object in a building: rooms, spots, metres
    result = plan_search(scene, "towel", start="r3")

See ``examples/complete_dsg.py`` and ``docs/dsg.md``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_API = {  # name -> "module" (same name there) or "module:attribute"
    "load_scene": "beliefscene.io.registry:load_any",
    "save_completion": "beliefscene.io.completion_file",
    "complete_scene": "beliefscene.pipeline.complete",
    "Completion": "beliefscene.core.completion",
    "load_run": "beliefscene.learning.inference",
    "Predictor": "beliefscene.learning.inference",
    "save_scene": "beliefscene.io.scene_json",
    "complete_dsg": "beliefscene.pipeline.complete",
    "scene_to_dsg": "beliefscene.io.dsg_writer",
    "predicted_nodes": "beliefscene.io.dsg_writer",
    "from_dsg": "beliefscene.io.dsg",
    "SceneGraph": "beliefscene.core.scene",
    "Room": "beliefscene.core.scene",
    "ObjectNode": "beliefscene.core.scene",
    "BlindNode": "beliefscene.core.scene",
    "Candidate": "beliefscene.core.scene",
    "Bounds": "beliefscene.core.scene",
    "BeliefSceneError": "beliefscene.core.errors",
    "plan_search": "beliefscene.navigation.search",
}
__all__ = [
    "BeliefSceneError",
    "BlindNode",
    "Bounds",
    "Candidate",
    "Completion",
    "ObjectNode",
    "Predictor",
    "Room",
    "SceneGraph",
    "__version__",
    "complete_dsg",
    "complete_scene",
    "from_dsg",
    "load_run",
    "load_scene",
    "plan_search",
    "predicted_nodes",
    "save_completion",
    "save_scene",
    "scene_to_dsg",
]  # fmt: skip

if TYPE_CHECKING:
    from beliefscene.core.completion import Completion
    from beliefscene.core.errors import BeliefSceneError
    from beliefscene.core.scene import BlindNode, Bounds, Candidate, ObjectNode, Room, SceneGraph
    from beliefscene.io.completion_file import save_completion
    from beliefscene.io.dsg import from_dsg
    from beliefscene.io.dsg_writer import predicted_nodes, scene_to_dsg
    from beliefscene.io.registry import load_any as load_scene
    from beliefscene.io.scene_json import save_scene
    from beliefscene.learning.inference import Predictor, load_run
    from beliefscene.navigation.search import plan_search
    from beliefscene.pipeline.complete import complete_dsg, complete_scene


def __getattr__(name: str) -> Any:
    target = _API.get(name)
    if target is None:
        raise AttributeError(f"module 'beliefscene' has no attribute {name!r}")
    module, _, attribute = target.partition(":")
    value = getattr(importlib.import_module(module), attribute or name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
