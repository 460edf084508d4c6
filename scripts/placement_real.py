"""Where blind nodes are placed, judged by the support rules and against where the hidden objects really are.

    python scripts/placement_real.py [--seeds 3] [--procedural 30] [--out benchmarks/results/placement_real.json]

Four sets of scenes, each with some objects of a known class (doors and windows aside) hidden and given to
their rooms as blind nodes (label and count), placed by ``complete_scene`` (no proposals):

- ``validation``: the four validation buildings (``../shared/data``: Gibson Allensville, Benevolence,
  Collierville; Matterport 17DRP5sb8fy), a third of the objects hidden, ``--seeds`` seeds (the protocol
  of the earlier placement numbers);
- ``matterport_10``: the Matterport house with 10 objects hidden, ``--seeds`` seeds (issue 33's trial);
- ``gibson_buildings``: the 16 further Gibson homes (``gibson3dsg-buildings``), a third hidden, one seed;
- ``procedural_test``: the first ``--procedural`` buildings of the test split of the 3 000-building
  procedural training set (seed 1), hidden by the dataset's own rule (``core.hiding.blind``).

Every placed node is judged (``composition.support.judge``: the rule it stands by and whether each check
holds; doors and windows also by whether they keep ``ClassFacts.neighbour_wall``, a preference, not a
check: ``neighbour_wall``, "kept of placed") and scored by its XY distance (metres) to the nearest hidden
object of its class in its room: centre to centre (``median_m``, ``within_1m``) and to the object's
footprint (``footprint_median_m``, the earlier number). Two baselines per node: the class prior's best cell
of the room (the training data's mean map, ``Predictor.search_prior``) and a random admissible cell (a pose
the support rules allow, seeded). Without the data it measures the procedural set only.
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from collections import Counter, defaultdict
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.composition.compose import inside_mask
from beliefscene.composition.proposals import NOT_PROPOSED
from beliefscene.composition.support import (
    admissible,
    cell_poses,
    judge,
    neighbour_rooms,
    neighbour_wall_ok,
    obstacles,
)
from beliefscene.core.classes import FACTS
from beliefscene.core.files import atomic_write_text
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.hiding import blind
from beliefscene.core.scene import BlindNode, ObjectNode, Room, SceneGraph
from beliefscene.data.dataset import assign_splits
from beliefscene.io.scene_json import load_scene
from beliefscene.lab.common import default_data_dir
from beliefscene.lab.real import load_building, validation_buildings
from beliefscene.learning.inference import Predictor, load_run
from beliefscene.navigation.evaluation import _footprint_distance
from beliefscene.pipeline.complete import complete_scene
from beliefscene.procedural import building_seed, generate_building

DATA = default_data_dir()
BUILDINGS = validation_buildings(DATA)
OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "placement_real.json"
PROCEDURAL_BUILDINGS, PROCEDURAL_SEED = 3000, 1
"""The procedural set whose test split is measured: the shipped model's training set (``beliefscene generate
procedural --buildings 3000 --seed 1``), its buildings as the generator makes them."""

Hidden = dict[str, list[ObjectNode]]


def hidden_scene(scene: SceneGraph, rng: np.random.Generator, count: int | None = None) -> tuple[SceneGraph, Hidden]:
    """The scene with ``count`` (None: a third) of its mapped objects hidden as blind nodes, and the hidden
    objects per room."""
    mapped = [(k, o) for k, room in enumerate(scene.rooms) for o in room.objects
              if (c := o.class_name) is not None and c not in NOT_PROPOSED]  # fmt: skip
    n = -(-len(mapped) // 3) if count is None else min(count, len(mapped))
    chosen = {id(mapped[i][1]) for i in rng.choice(len(mapped), n, replace=False)}
    rooms, hidden = [], {}
    for room in scene.rooms:
        gone = [o for o in room.objects if id(o) in chosen]
        counts = Counter(o.class_name for o in gone)
        nodes = tuple(BlindNode(str(c), n) for c, n in counts.items())
        rooms.append(replace(room, objects=tuple(o for o in room.objects if id(o) not in chosen), blind=nodes))
        hidden[room.id] = gone
    return replace(scene, rooms=tuple(rooms)), hidden


def scenes(seeds: int, procedural: int) -> Iterator[tuple[str, SceneGraph, Hidden]]:
    """(set, scene with hidden objects, hidden objects per room) of every set that has its data."""
    real = DATA.is_dir() and all(p.is_file() for p in BUILDINGS.values())
    if real:
        for name, path in BUILDINGS.items():
            scene = load_building(path)
            for seed in range(seeds):
                yield ("validation", *hidden_scene(scene, np.random.default_rng([seed, len(name)])))
        house = load_building(BUILDINGS["Matterport"])
        for seed in range(seeds):
            yield ("matterport_10", *hidden_scene(house, np.random.default_rng([seed, 10]), 10))
        for path in sorted((DATA / "gibson3dsg-buildings").glob("*.json")):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = load_scene(path)
            yield ("gibson_buildings", *hidden_scene(scene, np.random.default_rng([0, len(path.stem)])))
    test = np.flatnonzero(assign_splits(PROCEDURAL_BUILDINGS, PROCEDURAL_SEED) == 2)[:procedural]
    for index in test:
        scene = generate_building(building_seed(PROCEDURAL_SEED, int(index)))
        seen, hidden = blind(scene, np.random.default_rng([int(index), 33]))
        yield "procedural_test", seen, {room: list(objects) for room, objects in hidden.items()}


def prior_cell(room: Room, label: str, predictor: Predictor) -> tuple[float, float]:
    """The centre (x, y) of the class prior's best cell inside the room."""
    grid = predictor.grid
    prior = np.where(inside_mask(room, grid), predictor.search_prior()[predictor.classes.index(label)], -1.0)
    row, col = np.unravel_index(int(np.argmax(prior)), prior.shape)
    xs, ys = cell_centres(room.bounds, grid)
    return float(xs[col]), float(ys[row])


def random_admissible(room: Room, label: str, grid: int, rng: np.random.Generator) -> tuple[float, float] | None:
    """The (x, y) of a random admissible pose of the class in the room (observed objects only), or None."""
    poses = cell_poses(room, label, grid)
    ok = np.flatnonzero(admissible(room, poses, obstacles(room, label)))
    if not len(ok):
        return None
    pick = int(rng.choice(ok))
    return float(poses.centres[pick, 0]), float(poses.centres[pick, 1])


def _xy(a: tuple[float, ...], b: ObjectNode) -> float:
    return math.hypot(a[0] - b.position[0], a[1] - b.position[1])


def measure(seeds: int, procedural: int) -> dict[str, Any]:
    """The report: per set, judged checks and placement errors (see the module's docstring)."""
    predictor = load_run(None)
    rng = np.random.default_rng(33)
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    unplaced: Counter[str] = Counter()
    for name, seen, hidden in scenes(seeds, procedural):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            completion = complete_scene(seen, predictor, propose="never", open_vocabulary=False)
        neighbours = neighbour_rooms(completion.completed)
        for room in completion.completed.rooms:
            for node in room.blind:
                if node.position is None:
                    unplaced[name] += node.count
                    continue
                rule, checks = judge(room, node, room.blind)
                row: dict[str, Any] = {"label": node.label, "rule": rule, "checks": checks}
                facts = FACTS.get(node.label)
                if facts is not None and facts.neighbour_wall is not None:  # a door in a shared wall, a window not
                    row["neighbour_wall"] = bool(
                        neighbour_wall_ok(node.label, np.array([node.position[:2]]), room, neighbours[room.id])[0]
                    )
                truth = [o for o in hidden.get(room.id, []) if o.class_name == node.label]
                if truth and node.label in predictor.classes:
                    prior = prior_cell(room, node.label, predictor)
                    chance = random_admissible(room, node.label, predictor.grid, rng)
                    row["metres"] = min(_xy(node.position, o) for o in truth)
                    row["footprint_metres"] = min(_footprint_distance(node.position, o) for o in truth)
                    row["prior_metres"] = min(_xy(prior, o) for o in truth)
                    row["random_metres"] = None if chance is None else min(_xy(chance, o) for o in truth)
                rows[name].append(row)
    report: dict[str, Any] = {"seeds": seeds, "procedural_buildings": procedural}
    for name, selected in rows.items():
        report[name] = summary(selected) | {"unplaced": unplaced[name]}
    return report


def _errors(values: list[float]) -> dict[str, float]:
    d = np.array(values, np.float64)
    return {"median_m": round(float(np.median(d)), 3), "within_1m": round(float(np.mean(d <= 1.0)), 3)}


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per set: placed nodes, violations per check and per rule, and the placement errors."""
    violations: Counter[str] = Counter()
    by_rule: Counter[str] = Counter()
    failing: Counter[str] = Counter()
    for row in rows:
        by_rule[row["rule"]] += 1
        for check, holds in row["checks"].items():
            if not holds:
                violations[check] += 1
                failing[row["label"]] += 1
    scored = [r for r in rows if "metres" in r]
    out: dict[str, Any] = {"placed": len(rows), "rules": dict(by_rule), "violations": sum(violations.values()),
                           "violations_by_check": dict(violations), "violations_by_class": dict(failing),
                           "scored": len(scored)}  # fmt: skip
    walled = Counter((r["label"], r["neighbour_wall"]) for r in rows if "neighbour_wall" in r)
    out["neighbour_wall"] = {label: f"{walled[(label, True)]} of {walled[(label, True)] + walled[(label, False)]}"
                             for label in sorted({label for label, _ in walled})}  # fmt: skip
    if scored:
        chance = [r["random_metres"] for r in scored if r["random_metres"] is not None]
        out["placed_error"] = _errors([r["metres"] for r in scored])
        out["placed_error"]["footprint_median_m"] = round(float(np.median([r["footprint_metres"] for r in scored])), 3)
        out["class_prior_best_cell"] = _errors([r["prior_metres"] for r in scored])
        out["random_admissible_cell"] = _errors(chance) if chance else None
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--procedural", type=int, default=30, help="procedural test buildings (0: none)")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    report = measure(args.seeds, args.procedural)
    atomic_write_text(args.out, json.dumps(report, indent=1) + "\n")
    for key, value in report.items():
        print(key, value)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
