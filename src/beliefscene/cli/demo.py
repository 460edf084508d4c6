"""``beliefscene demo``: the main job end to end on the embedded default data.

1. generate procedural buildings (the embedded default data),
2. load the model shipped in the package (or train one with the default preset: ``--retrain``),
3. evaluate it against the prior and uniform baselines (each also searched with the model's plan) on the test split,
4. turn one unseen test building into a Belief Scene Graph (hide some objects as blind nodes),
   complete it, and write the completed BSG, its heatmaps and the figures; the same for the
   hand-written field-test example,
5. search that building for one of its hidden objects (and a real Gibson building when ``../shared/data``
   holds it): ``plan.json`` (``beliefscene.plan/1``), the plan figure and one line per search.
Every step resumes: a second run reuses the data and run folders it finds in ``--out``.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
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


REAL_BUILDING = (Path("../shared/data/gibson3dsg/3DSceneGraph_Allensville.npz"), "towel", "r4")
"""The real building the demo also searches (relative to the working folder; skipped when absent): file,
target, start room."""
FOUND_P = 0.9
"""The printed search line says within how many metres the target is found with this probability."""


def search_line(plan: dict[str, Any]) -> str:
    """``"towel: first bathroom r3, expected 12.3 m, found with P 0.9 within 25.0 m"`` from a plan dict (the
    first room visited that is not searched already)."""
    fresh = [r for r in plan["rooms"] if r["id"] not in plan["coverage"]["searched"]]  # covered ones: looked at again
    first = fresh[0]["name"] if fresh else "-"
    within = next((w["distance"] for w in plan["waypoints"] if w["found_probability"] >= FOUND_P), None)
    found = f"found with P {FOUND_P:g} within {within:.1f} m" if within is not None else f"P {FOUND_P:g} not reached"
    return (f"{plan['target']}: first {first}, expected {plan['expected_distance']:.1f} m, {found} "
            f"(full sweep {plan['sweep_length']:.1f} m)")  # fmt: skip


def _search_step(
    bsg: SceneGraph,
    hidden: dict[str, tuple[ObjectNode, ...]],
    predictor: Predictor,
    out: Path,
    real: Path | None,
) -> list[Path]:
    """Step 5: search the example building for a towel (else its first object of a class), every instance
    taken out of the graph, and ``real`` (REAL_BUILDING's target and start) when it exists."""
    import warnings

    from beliefscene.figures.plan import plot_plan
    from beliefscene.navigation.search import plan_search, plan_to_dict
    from beliefscene.navigation.session import SearchSession
    from beliefscene.navigation.targets import NOT_TARGETS

    held = [(room.id, o.class_name) for room in bsg.rooms for o in room.objects]
    held += [(room, o.class_name) for room, objects in hidden.items() for o in objects]
    classes = [label for _, label in held if label is not None and label not in NOT_TARGETS]
    target = "towel" if "towel" in classes or not classes else classes[0]
    where = sorted({room for room, label in held if label == target})
    unseen = [replace(room, objects=tuple(o for o in room.objects if o.class_name != target)) for room in bsg.rooms]
    bsg = replace(bsg, rooms=tuple(unseen))  # every instance unseen, as in an evaluation episode
    searches: list[tuple[SceneGraph, Path | None, str, str, str]] = [(bsg, None, target, bsg.rooms[0].id, "example")]
    if real is not None and real.is_file():
        from beliefscene.io.registry import load_any
        from beliefscene.ontology.resolve import resolve_labels

        scene, _ = resolve_labels(load_any(real), source=real)
        searches.append((scene, real, REAL_BUILDING[1], REAL_BUILDING[2], real.stem.split("_")[-1].lower()))
    else:
        print(f"(no {REAL_BUILDING[0]}: the real-building search is skipped)")
    written: list[Path] = []
    for scene, path, label, start, name in searches:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # connectivity notes; the plan records its source
            result = plan_search(scene, label, start, predictor=predictor, scene_path=path)
        plan = plan_to_dict(result)
        plan_path, figure = out / "search" / f"{name}_plan.json", out / "figures" / f"{name}_plan.png"
        plan_path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(plan_path, json.dumps(plan, indent=1) + "\n")
        written += [plan_path, plot_plan(scene, result, figure)]
        order = list(result.plan.room_order)
        hid = [f"{room} (room {order.index(room) + 1} of {len(order)})" for room in where if room in order]
        truth = f"; the building's {label}s are in {', '.join(hid)}" if hid and path is None else ""
        print(f"{scene.id}: {search_line(plan)}{truth}")
        if path is None and not result.observed and plan["rooms"]:  # the robot looks there and misses: ask again
            first = plan["rooms"][0]
            walk = [tuple(plan["start"])] + [
                tuple(w["position"]) for w in plan["waypoints"] if w["room"] == first["id"]
            ]
            session = SearchSession(scene, label, start, predictor=predictor)
            session.observe(walked=walk, searched_rooms=[first["id"]])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                again = session.plan()
            print(f"  after searching {first['name']} without seeing one: {search_line(again)}")
    return written


def run_demo(
    out: str | Path, retrain: bool = False, buildings: int = DEMO_BUILDINGS, real: Path | None = REAL_BUILDING[0]
) -> dict[str, Any]:
    """Run every step into ``out``; returns the report and the paths written. ``real``: a real building to
    search as well in step 5 (None or a missing file: skipped)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = _step(f"1/5 generating {buildings} procedural buildings (seed {DEMO_SEED})")
    data = out / "data"
    if (data / "meta.json").is_file():
        dataset = load_dataset(data)
        print(f"reusing {data}")
    else:
        dataset = build_procedural(buildings, data, seed=DEMO_SEED)
    summary = dataset.meta["summary"]
    print(f"{summary['buildings']} buildings, {summary['rooms']} rooms, {summary['samples']} room samples")

    _step("2/5 model")
    predictor = _model(out, retrain)

    _step("3/5 evaluating on the test split against the prior and uniform baselines, unplanned and planned")
    report = evaluate_predictor(predictor, dataset, "test")
    atomic_write_text(out / "report.json", json.dumps(report, indent=1) + "\n")
    print("\n\n".join(format_tables(report).split("\n\n")[:2]))  # the summary table

    _step("4/5 completing an unseen building and the field-test example")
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
    searching = _step("5/5 searching the building for a hidden object, and a real building")
    written += _search_step(bsg, hidden, predictor, out, real)
    print(f"searches in {time.perf_counter() - searching:.1f} s")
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
