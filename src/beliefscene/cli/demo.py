"""``beliefscene demo``: the main job end to end on the embedded default data.

1. generate procedural buildings (the embedded default data),
2. load the model shipped in the package (or train one with the default preset: ``--retrain``),
3. evaluate it against the prior and uniform baselines (each also searched with the model's plan) on the test split,
4. turn one unseen test building into a Belief Scene Graph (hide some objects as blind nodes),
   complete it, and write the completed BSG, its heatmaps and the figures; the same for the
   hand-written field-test example.
Every step resumes: a second run reuses the data and run folders it finds in ``--out``.
"""

from __future__ import annotations

import json
import time
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.core.files import atomic_write_text
from beliefscene.core.hiding import blind
from beliefscene.core.scene import ObjectNode, SceneGraph
from beliefscene.data.dataset import build_procedural, load_dataset
from beliefscene.io.completion_file import write_completion
from beliefscene.io.scene_json import load_scene, save_scene
from beliefscene.learning.evaluate import evaluate_predictor, format_tables
from beliefscene.learning.inference import Predictor, load_run
from beliefscene.learning.models import SHIPPED_ARCHITECTURE
from beliefscene.learning.run import RunFolder, shipped_model_dir
from beliefscene.pipeline.complete import complete_scene, write_figures
from beliefscene.procedural import building_seed, generate_building

DEMO_BUILDINGS = 200
RETRAIN_EPOCHS = 8
"""``--retrain`` trains the shipped architecture with the default preset for at most 8 epochs (minutes on 2 cores)."""
DEMO_SEED = 2026
"""Differs from the seed of the shipped model's training data, so every demo building is unseen."""


def _step(message: str) -> float:
    print(f"\n==> {message}", flush=True)
    return time.perf_counter()


def _model(out: Path, retrain: bool) -> Predictor:
    if not retrain and RunFolder(shipped_model_dir()).config.is_file():
        predictor = load_run(None)
        print(f"using the shipped model ({predictor.config['model']}, trained on {predictor.config['data']})")
        return predictor
    from beliefscene.learning.train import TrainConfig, train

    run = out / "run"
    resume = RunFolder(run).last.is_file()
    config = TrainConfig.for_model(load_dataset(out / "data"), SHIPPED_ARCHITECTURE, epochs=RETRAIN_EPOCHS)
    train(config, run, resume=resume)
    return load_run(run)


FIELD_TEST = "resources/field_test.json"
"""The hand-written field-test scene shipped in the package (read through ``importlib.resources``)."""


def field_test_scene() -> SceneGraph:
    """The shipped field-test scene (``FIELD_TEST``), as a scene graph."""
    with resources.as_file(resources.files("beliefscene").joinpath(FIELD_TEST)) as path:
        return load_scene(path)


def example_building(index: int) -> tuple[SceneGraph, dict[str, tuple[ObjectNode, ...]]]:
    """Building ``index`` of the demo's data as a Belief Scene Graph (objects hidden by the hiding rule of
    the training samples, ``transforms.blind``), and the hidden objects per room id."""
    return blind(generate_building(building_seed(DEMO_SEED, index)), np.random.default_rng(DEMO_SEED))


def run_demo(out: str | Path, retrain: bool = False, buildings: int = DEMO_BUILDINGS) -> dict[str, Any]:
    """Run every step into ``out``; returns the report and the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = _step(f"1/4 generating {buildings} procedural buildings (seed {DEMO_SEED})")
    data = out / "data"
    if (data / "meta.json").is_file():
        dataset = load_dataset(data)
        print(f"reusing {data}")
    else:
        dataset = build_procedural(buildings, data, seed=DEMO_SEED)
    summary = dataset.meta["summary"]
    print(f"{summary['buildings']} buildings, {summary['rooms']} rooms, {summary['samples']} room samples")

    _step("2/4 model")
    predictor = _model(out, retrain)

    _step("3/4 evaluating on the test split against the prior and uniform baselines, unplanned and planned")
    report = evaluate_predictor(predictor, dataset, "test")
    atomic_write_text(out / "report.json", json.dumps(report, indent=1) + "\n")
    print("\n\n".join(format_tables(report).split("\n\n")[:2]))  # the summary table

    _step("4/4 completing an unseen building and the field-test example")
    test_buildings = np.flatnonzero(dataset.arrays["building_split"] == 2)
    bsg, hidden = example_building(int(test_buildings[0]) if len(test_buildings) else 0)
    save_scene(bsg, out / "example_bsg.json")
    completion = complete_scene(bsg, predictor)
    write_completion(completion, out / "example_completed.json")
    figures = write_figures(completion, out / "figures")
    written = [out / "report.json", out / "example_bsg.json", out / "example_completed.json", *figures]
    field_completion = complete_scene(field_test_scene(), predictor, source=f"beliefscene/{FIELD_TEST}")
    write_completion(field_completion, out / "field_test_completed.json")
    written += write_figures(field_completion, out / "figures" / "field_test")
    model = report["methods"]["model"]["search_cost"]["mean"]
    best = report["best_baseline"]
    print(
        f"\nsearch cost (fraction of cells searched before finding a hidden object): model {model:.3f}, "
        f"best baseline {best['name']} {best['search_cost']:.3f} (model / best = {model / best['search_cost']:.2f})"
    )
    print(f"hidden objects of the example building: {sum(len(v) for v in hidden.values())}")
    print(f"\ndone in {time.perf_counter() - started:.0f} s. Outputs in {out.resolve()}:")
    for path in written[:6]:
        print(f"  {path}")
    if len(written) > 6:
        print(f"  ... and {len(written) - 6} more figures in {out / 'figures'}")
    return {"report": report, "written": [str(p) for p in written]}
