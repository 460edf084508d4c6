"""beliefscene: commonsense scene composition on Belief Scene Graphs.

The pipeline, stage -> module -> main function (the design: ``docs/design.md``)::

    read a source    sources/                         sources.load_any, sources.procedural.generate_building
    scene graph      scene, scene_io, labels          scene_io.load_scene, scene_io.save_scene, labels.map_label
    heatmaps         heatmaps                         heatmaps.room_footprints, heatmaps.expected_occupancy
    BSG samples      transforms                       transforms.choose_hidden, transforms.blind
    dataset          dataset                          dataset.build_procedural, dataset.load_dataset
    graph            graph                            graph.BatchBuilder.build, graph.scene_to_batch
    model            models                           models.build_model (registry models.MODELS)
    training         train                            train.train (presets train.PRESETS)
    evaluation       metrics, evaluate                metrics.room_metrics, evaluate.evaluate_predictor
    inference        inference                        inference.load_run, Predictor.predict_scene
    composition      composition, search              composition.compose_scene, search.plan_scores
    completion       predict, api                     predict.complete_scene, api.save_completion
    robot output     dsg_write, live                  dsg_write.complete_dsg, live.run_live
    ontology         ontology/                        ontology.build_ontology, ontology.default_ontology
    the main job     demo                             demo.run_demo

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
