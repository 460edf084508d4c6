"""Targets outside the 35 classes on the real buildings: is the plan's first room right more often than a
room chosen in proportion to its floor area?

    python scripts/other_targets_real.py [--out benchmarks/results/other_targets_real.json]

For every validation building (``../shared/data``: Gibson Allensville, Benevolence, Collierville, with their
doors; Matterport 17DRP5sb8fy, with its navigation graph) and every raw label of its objects that names
none of the classes (the synonym table knows no class for it and it is no structure: bottle, bowl,
cup, keyboard, ...), all the objects with that label are removed and ``beliefscene.plan_search`` is asked
for the label from every room. Scored: the plan's first room holds one (``first_room_right``; mostly the
start room, searched first as it costs no walk), the room of highest P(target there) holds one
(``likeliest_room_right``), against the floor-area share of the rooms that hold one (a room drawn in
proportion to its area), and the rank of the first right room in the plan's room order. Without the data
it says so and exits 0.
"""

from __future__ import annotations

import argparse
import json
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_write_text
from beliefscene.core.labels import lookup_label, map_label
from beliefscene.core.scene import SceneGraph
from beliefscene.lab.common import default_data_dir
from beliefscene.lab.real import load_building, validation_buildings
from beliefscene.learning.inference import load_run
from beliefscene.navigation.connectivity import connectivity_for
from beliefscene.navigation.search import plan_search
from beliefscene.ontology import default_ontology

DATA = default_data_dir()
BUILDINGS = validation_buildings(DATA)
OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "other_targets_real.json"


def outside_labels(scene: SceneGraph) -> list[str]:
    """Raw labels of the building's objects that name no class and are no structure."""
    raw = {o.raw_label or o.label for room in scene.rooms for o in room.objects}
    return sorted(label for label in raw if map_label(label) is None and lookup_label(label) != "-")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if not DATA.is_dir() or not all(p.is_file() for p in BUILDINGS.values()):
        print(f"real data not found under {DATA}: nothing measured")
        return 0
    predictor, ontology = load_run(None), default_ontology()
    per_building: dict[str, dict[str, Any]] = {}
    episodes: list[dict[str, Any]] = []
    for name, path in BUILDINGS.items():
        scene = load_building(path)
        connectivity = connectivity_for(scene, None, path)
        areas = np.array([room.bounds.area for room in scene.rooms])
        rows: list[dict[str, Any]] = []
        for label in outside_labels(scene):
            holds = [any((o.raw_label or o.label) == label for o in room.objects) for room in scene.rooms]
            left = replace(scene, rooms=tuple(replace(room, objects=tuple(o for o in room.objects
                           if (o.raw_label or o.label) != label)) for room in scene.rooms))  # fmt: skip
            chance = float(areas[np.array(holds)].sum() / areas.sum())
            holding = {room.id for room, h in zip(scene.rooms, holds, strict=True) if h}
            for room in scene.rooms:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    try:
                        plan = plan_search(left, label, room.id, predictor=predictor, ontology=ontology,
                                           connectivity=connectivity)  # fmt: skip
                    except BeliefSceneError as error:
                        print(f"{name}: {label!r} skipped ({error})")
                        break
                order = list(plan.plan.room_order)
                likeliest = max(plan.room_probabilities, key=lambda r: plan.room_probabilities[r])
                rank = next((k for k, r in enumerate(order) if r in holding), len(order))
                rows.append({"label": label, "class": plan.target_class, "start": room.id,
                             "first_room_right": order[:1] == [order[rank]] if rank < len(order) else False,
                             "likeliest_room_right": likeliest in holding, "rank": rank + 1,
                             "area_chance": chance})  # fmt: skip
        episodes.extend(rows)
        per_building[name] = {
            "labels": sorted({str(r["label"]) for r in rows}),
            "episodes": len(rows),
            "first_room_right": round(float(np.mean([r["first_room_right"] for r in rows])), 3) if rows else None,
            "likeliest_room_right": round(float(np.mean([r["likeliest_room_right"] for r in rows])), 3)
            if rows
            else None,
            "area_chance": round(float(np.mean([r["area_chance"] for r in rows])), 3) if rows else None,
            "mean_rank": round(float(np.mean([r["rank"] for r in rows])), 2) if rows else None,
        }
        print(name, per_building[name])
    pooled = {"episodes": len(episodes),
              "first_room_right": round(float(np.mean([r["first_room_right"] for r in episodes])), 3),
              "likeliest_room_right": round(float(np.mean([r["likeliest_room_right"] for r in episodes])), 3),
              "area_chance": round(float(np.mean([r["area_chance"] for r in episodes])), 3)}  # fmt: skip
    print("all", pooled)
    report = {"buildings": per_building, "all": pooled}
    atomic_write_text(args.out, json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
