"""What the time budget costs in plan quality: E[D] under the default budget over E[D] of the exact programme.

For every given real building (the three Gibson buildings with their maps, the Matterport house, the 16
Gibson homes without doors) and procedural buildings, every class the building holds (doors and windows
aside) is searched for from up to ``--starts`` start rooms, with the beliefs ``beliefscene search`` builds
(shipped model and ontology). Each search is planned twice by ``plan_independent``: under the default
``TIME_BUDGET_MS`` and with an unbounded budget (exact where the target has at most ``EXACT_ROOMS``
rooms of positive mass; searches above are left out). Both are scored by their own model's expected
distance. Prints the mean ratio per source and writes ``benchmarks/results/bench_planner_quality.json``.

    python benchmarks/bench_planner_quality.py [--starts 3] [--procedural 8]
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import SceneGraph
from beliefscene.io.registry import load_any
from beliefscene.learning.inference import Predictor, load_run
from beliefscene.navigation.beliefs import (
    half_size,
    presence_probabilities,
    room_beliefs,
    search_maps,
    with_presence,
)
from beliefscene.navigation.connectivity import connectivity_for
from beliefscene.navigation.planner import TIME_BUDGET_MS, plan_independent
from beliefscene.navigation.search import SENSING_RADIUS_M, resolve_start
from beliefscene.navigation.targets import NOT_TARGETS
from beliefscene.navigation.travel import TravelModel
from beliefscene.ontology import Ontology, default_ontology
from beliefscene.ontology.resolve import resolve_labels

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
RESULTS = Path(__file__).resolve().parent / "results" / "bench_planner_quality.json"
EXACT_ROOMS = 15
"""The reference is exact up to this many rooms of positive mass (2 x 0.25 s per search at 15)."""


def real_buildings() -> dict[str, list[Path]]:
    """The given real buildings by source."""
    return {
        "validation": [*sorted((DATA / "gibson3dsg").glob("3DSceneGraph_*.npz")), DATA / "mp3d" / "17DRP5sb8fy.house"],
        "gibson-homes": sorted((DATA / "gibson3dsg-buildings").glob("*.json")),
    }


def procedural(count: int, seed: int) -> list[SceneGraph]:
    """``count`` procedural buildings of the generator's default kind."""
    from beliefscene.procedural import generate_buildings

    return list(generate_buildings(count, seed))


def ratios(
    scene: SceneGraph, path: Path | None, predictor: Predictor, ontology: Ontology, starts: int
) -> list[dict[str, float]]:
    """One entry per (class, start room): the two expected distances and the default plan's method."""
    connectivity = connectivity_for(scene, None, path)
    travel = TravelModel(scene, connectivity)
    present = sorted({c for r in scene.rooms for o in r.objects if (c := o.class_name) in CLASSES})
    out = []
    for target in [c for c in present if c not in NOT_TARGETS]:
        presence = presence_probabilities(scene, target, ontology)
        if int(np.sum(presence > 0)) > EXACT_ROOMS:
            continue
        maps = search_maps(scene, target, predictor)
        beliefs = with_presence(
            room_beliefs(scene, presence, maps, SENSING_RADIUS_M, predictor.grid, half_size(target)), presence
        )
        for room in scene.rooms[:starts]:
            point, start_room = resolve_start(scene, travel, room.id)
            began = time.perf_counter()
            default = plan_independent(point, start_room, beliefs, travel)
            default_ms = (time.perf_counter() - began) * 1e3
            exact = plan_independent(point, start_room, beliefs, travel, time_budget_ms=math.inf)
            if exact.expected_distance > 0:
                out.append({"ratio": default.expected_distance / exact.expected_distance,
                            "exact": default.method == "exact", "ms": default_ms})  # fmt: skip
    return out


def main() -> None:
    """Run every source and write the JSON results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=3)
    parser.add_argument("--procedural", type=int, default=8)
    args = parser.parse_args()
    warnings.simplefilter("ignore", BeliefSceneWarning)
    predictor, ontology = load_run(None), default_ontology()
    entries: dict[str, list[dict[str, float]]] = {}
    for source, paths in real_buildings().items():
        for path in paths:
            if path.exists():
                scene, _ = resolve_labels(load_any(path), source=path)
                rows = ratios(scene, path, predictor, ontology, args.starts)
                entries.setdefault(source, []).extend(rows)
                print(f"{path.name}: {len(rows)} searches", flush=True)
    for scene in procedural(args.procedural, 0):
        entries.setdefault("procedural", []).extend(ratios(scene, None, predictor, ontology, args.starts))
    report: dict[str, object] = {"time_budget_ms": TIME_BUDGET_MS, "starts": args.starts, "sources": {}}
    for source, rows in entries.items():
        r = np.array([row["ratio"] for row in rows])
        summary = {
            "searches": len(rows),
            "mean_ratio": round(float(r.mean()), 5),
            "max_ratio": round(float(r.max()), 5),
            "worse_share": round(float(np.mean(r > 1 + 1e-9)), 4),
            "exact_share": round(float(np.mean([row["exact"] for row in rows])), 4),
            "default_ms_median": round(float(np.median([row["ms"] for row in rows])), 2),
        }
        report["sources"][source] = summary  # type: ignore[index]
        print(f"{source:14s} {json.dumps(summary)}")
    RESULTS.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
