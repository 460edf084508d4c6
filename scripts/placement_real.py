"""Where blind nodes are placed against where the hidden objects really are, on the real buildings.

    python scripts/placement_real.py [--seeds 3] [--out benchmarks/results/placement_real.json]

In each validation building (``../shared/data``: Gibson Allensville, Benevolence, Collierville; Matterport
17DRP5sb8fy), for every seed a third of the objects of a known class (doors and windows aside) is hidden
and given to its room as blind nodes (label and count); ``complete_scene`` places them (no proposals).
Each placed node is scored by its XY distance (metres) to the nearest hidden object of its class in its
room, and against a random point of the room (seeded). Prints the median and mean, for all classes and
for the table-top classes, how many placed nodes lie inside the footprint of an observed piece of
furniture of another class that is not a support (a lamp in the sofa), how many table-top nodes stand on a
support (inside its footprint, at its top: a lamp on the table), how many lie inside any observed object
of a known class otherwise (``inside_any_object_not_on_top``: its own class and supports included, a chair
under a table too) and how many blind nodes were left unplaced (no free cell in the room); writes the
JSON. Without the data it says so and exits 0.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.composition.compose import MAX_SUPPORT_TOP_M
from beliefscene.composition.proposals import NOT_PROPOSED
from beliefscene.core.classes import SUPPORT_CLASSES, TABLETOP_HALF_HEIGHT_M
from beliefscene.core.files import atomic_write_text
from beliefscene.core.scene import BlindNode, ObjectNode, SceneGraph
from beliefscene.lab.common import default_data_dir
from beliefscene.lab.real import load_building, validation_buildings
from beliefscene.learning.inference import load_run
from beliefscene.navigation.evaluation import _footprint_distance
from beliefscene.pipeline.complete import complete_scene

DATA = default_data_dir()
BUILDINGS = validation_buildings(DATA)
OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "placement_real.json"


def hidden_scene(scene: SceneGraph, rng: np.random.Generator) -> tuple[SceneGraph, dict[str, list[ObjectNode]]]:
    """The scene with a third of its mapped objects hidden as blind nodes, and the hidden objects per room."""
    mapped = [(k, o) for k, room in enumerate(scene.rooms) for o in room.objects
              if (c := o.class_name) is not None and c not in NOT_PROPOSED]  # fmt: skip
    chosen = {id(mapped[i][1]) for i in rng.choice(len(mapped), -(-len(mapped) // 3), replace=False)}
    rooms, hidden = [], {}
    for room in scene.rooms:
        gone = [o for o in room.objects if id(o) in chosen]
        counts = Counter(o.class_name for o in gone)
        blind = tuple(BlindNode(str(c), n) for c, n in counts.items())
        rooms.append(replace(room, objects=tuple(o for o in room.objects if id(o) not in chosen), blind=blind))
        hidden[room.id] = gone
    return replace(scene, rooms=tuple(rooms)), hidden


def _inside_other(point: tuple[float, float, float], label: str, room: Any) -> bool:
    """Whether a point lies inside the footprint of an observed piece of furniture of another class (walls
    and floors aside) that is not a support."""
    return any(_footprint_distance(point, o) == 0.0 and o.size is not None and (c := o.class_name) != label
               and c is not None and c not in SUPPORT_CLASSES and c not in NOT_PROPOSED
               for o in room.objects)  # fmt: skip


def _inside_any(point: tuple[float, float, float], room: Any) -> bool:
    """Whether a point lies inside the footprint of any observed object of a known class (doors and windows
    aside), of its own class and supports included: the count the placement rule must bring to 0 apart
    from table-top nodes on a support (``_on_top``)."""
    return any(_footprint_distance(point, o) == 0.0 and o.size is not None and (c := o.class_name) is not None
               and c not in NOT_PROPOSED for o in room.objects)  # fmt: skip


def _on_top(point: tuple[float, float, float], label: str, room: Any) -> bool:
    """Whether a table-top class's point lies inside the footprint of a support at most ``MAX_SUPPORT_TOP_M``
    high, at the highest such support's top plus the class's half height (within the room's z range)."""
    floor, ceiling = room.bounds.min[2], room.bounds.max[2]
    tops = [o.position[2] + o.size[2] / 2 for o in room.objects
            if o.size is not None and o.class_name in SUPPORT_CLASSES and _footprint_distance(point, o) == 0.0
            and o.position[2] + o.size[2] / 2 - floor <= MAX_SUPPORT_TOP_M]  # fmt: skip
    if label not in TABLETOP_HALF_HEIGHT_M or not tops:
        return False
    z = min(max(max(tops) + TABLETOP_HALF_HEIGHT_M[label], floor), max(floor, ceiling))
    return math.isclose(point[2], z, abs_tol=1e-6)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if not DATA.is_dir() or not all(p.is_file() for p in BUILDINGS.values()):
        print(f"real data not found under {DATA}: nothing measured")
        return 0
    predictor = load_run(None)
    rows: list[tuple[str, float, float, bool, bool, bool]] = []  # class, metres, random, inside another, on top, any
    unplaced = 0
    for name, path in BUILDINGS.items():
        scene = load_building(path)
        for seed in range(args.seeds):
            rng = np.random.default_rng([seed, len(name)])
            seen, hidden = hidden_scene(scene, rng)
            completion = complete_scene(seen, predictor, propose="never", open_vocabulary=False)
            for room in completion.completed.rooms:
                low, high = room.bounds.min, room.bounds.max
                for node in room.blind:
                    truth = [o for o in hidden[room.id] if o.class_name == node.label]
                    unplaced += node.position is None
                    if node.position is None or not truth:
                        continue
                    guess = (float(rng.uniform(low[0], high[0])), float(rng.uniform(low[1], high[1])), 0.0)
                    metres = min(_footprint_distance(node.position, o) for o in truth)
                    chance = min(_footprint_distance(guess, o) for o in truth)
                    inside = _inside_other(node.position, node.label, room)
                    on_top = _on_top(node.position, node.label, room)
                    anywhere = _inside_any(node.position, room) and not on_top
                    rows.append((node.label, metres, chance, inside, on_top, anywhere))

    def stats(selected: list[tuple[str, float, float, bool, bool, bool]]) -> dict[str, Any]:
        d = np.array([r[1] for r in selected])
        g = np.array([r[2] for r in selected])
        return {"placed": len(selected), "median_m": round(float(np.median(d)), 3), "mean_m": round(float(d.mean()), 3),
                "random_median_m": round(float(np.median(g)), 3),
                "inside_another_object": int(sum(r[3] for r in selected)),
                "on_top": int(sum(r[4] for r in selected)),
                "inside_any_object_not_on_top": int(sum(r[5] for r in selected))}  # fmt: skip

    report = {"seeds": args.seeds, "unplaced": unplaced, "all": stats(rows),
              "table_top": stats([r for r in rows if r[0] in TABLETOP_HALF_HEIGHT_M])}  # fmt: skip
    atomic_write_text(args.out, json.dumps(report, indent=1) + "\n")
    for key in ("all", "table_top"):
        print(key, report[key])
    print("unplaced", unplaced)
    return 0 if math.isfinite(report["all"]["median_m"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
