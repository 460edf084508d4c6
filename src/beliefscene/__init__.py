"""beliefscene: commonsense scene composition on Belief Scene Graphs.

The Python API (everything in ``__all__``; loaded on first use, so ``import beliefscene`` stays light)::

    from beliefscene import load_scene, load_run, complete_scene, save_completion
    scene = load_scene("house.json")            # scene JSON, .house, .npz, .sparkdsg / Spark-DSG JSON
    completion = complete_scene(scene, load_run(None))  # None: the shipped model (or a run folder)
    save_completion(completion, "completed.json")    # or "completed.sparkdsg"

    from beliefscene import complete_dsg, predicted_nodes   # spark_dsg graphs in memory (Hydra)
    completed_graph, completion = complete_dsg(graph)
    for node in predicted_nodes(completed_graph): ...

See ``examples/complete_dsg.py`` and ``docs/dsg.md``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_API = {
    "load_scene": "beliefscene.api",
    "save_completion": "beliefscene.api",
    "complete_scene": "beliefscene.predict",
    "Completion": "beliefscene.predict",
    "load_run": "beliefscene.inference",
    "Predictor": "beliefscene.inference",
    "save_scene": "beliefscene.scene_io",
    "complete_dsg": "beliefscene.dsg_write",
    "scene_to_dsg": "beliefscene.dsg_write",
    "predicted_nodes": "beliefscene.dsg_write",
    "from_dsg": "beliefscene.sources.dsg",
    "SceneGraph": "beliefscene.scene",
    "Room": "beliefscene.scene",
    "ObjectNode": "beliefscene.scene",
    "BlindNode": "beliefscene.scene",
    "Candidate": "beliefscene.scene",
    "Bounds": "beliefscene.scene",
    "BeliefSceneError": "beliefscene.errors",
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
    "predicted_nodes",
    "save_completion",
    "save_scene",
    "scene_to_dsg",
]  # fmt: skip

if TYPE_CHECKING:
    from beliefscene.api import load_scene, save_completion
    from beliefscene.dsg_write import complete_dsg, predicted_nodes, scene_to_dsg
    from beliefscene.errors import BeliefSceneError
    from beliefscene.inference import Predictor, load_run
    from beliefscene.predict import Completion, complete_scene
    from beliefscene.scene import BlindNode, Bounds, Candidate, ObjectNode, Room, SceneGraph
    from beliefscene.scene_io import save_scene
    from beliefscene.sources.dsg import from_dsg


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'beliefscene' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
