"""Blind-node proposals for plain scene graphs of the real buildings: precision and recall.

    python scripts/proposals_real.py [--ontology shipped|FILE] [--seeds 20] [--out FILE.json]

For each real building in ``../shared/data`` (Gibson 3D Scene Graph Allensville, Benevolence,
Collierville; Matterport3D 17DRP5sb8fy) and each seed, a third of the building's objects (those
whose label maps to a class; rounded up) is hidden at random (``lab.protocol.hidden_split``). Every
room then gets the blind nodes ``composition.propose_room`` proposes from its visible objects and its
box: the room type is *not* given (a plain scene graph), it is inferred through the room-type posterior. Two settings:
"single room" (a robot that has seen one room: the labeller's vocabulary is judged from the room's
own labels) and "whole building" (from every visible label of the building); and, for reference, a
single room whose type the scene graph gives (one-hot posterior). A proposal is right
when its class is among the classes of the room's hidden objects; precision is over proposals,
recall over (room, hidden class) pairs. Doors and windows are never proposed and not counted.
Printed for several thresholds ``min_probability`` (the default is ``PROPOSAL_PROBABILITY``), and
for the baseline that proposes the two classes most often present in rooms of the other buildings
that the room does not show.
"""

from __future__ import annotations

import argparse
import json
import random
from collections import Counter
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from beliefscene.composition.proposals import MAX_PROPOSALS, NOT_PROPOSED, PROPOSAL_PROBABILITY, propose_room
from beliefscene.core.labels import coco_labelled_probability
from beliefscene.core.scene import SceneGraph
from beliefscene.lab.protocol import hidden_split, visible_objects
from beliefscene.lab.real import load_building, validation_buildings
from beliefscene.ontology import Ontology, default_ontology, load_ontology

BUILDINGS = validation_buildings()
THRESHOLDS = tuple(sorted({0.1, 0.15, PROPOSAL_PROBABILITY, 0.25, 0.3, 0.4, 0.5}))


def run(
    scenes: dict[str, SceneGraph],
    propose,
    seeds: int,
) -> dict[str, dict[str, float]]:
    """Precision, recall and proposals per room of ``propose(name, scene, room_index, split) -> set`` per
    building (``split``: ``hidden_split``'s (visible, hidden) classes of every room)."""
    results: dict[str, dict[str, float]] = {}
    total = Counter[str]()
    for name, scene in scenes.items():
        c = Counter[str]()
        for seed in range(seeds):
            split = hidden_split(scene, random.Random(seed))
            for k, (_, hidden) in enumerate(split):
                guess = propose(name, scene, k, split)
                c["rooms"] += 1
                c["proposed"] += len(guess)
                c["right"] += len(guess & hidden)
                c["pairs"] += len(hidden)
        total.update(c)
        results[name] = _scores(c)
    results["all"] = _scores(total)
    return results


def _scores(c: Counter[str]) -> dict[str, float]:
    return {
        "precision": round(c["right"] / max(c["proposed"], 1), 3),
        "recall": round(c["right"] / max(c["pairs"], 1), 3),
        "per_room": round(c["proposed"] / max(c["rooms"], 1), 2),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ontology", default="shipped")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    missing = [str(p) for p in BUILDINGS.values() if not p.is_file()]
    if missing:
        print(f"real data not found: {', '.join(missing)}")
        return 1
    ontology: Ontology = default_ontology() if args.ontology == "shipped" else load_ontology(args.ontology)
    scenes = {name: load_building(path) for name, path in BUILDINGS.items()}

    def by_ontology(threshold: float, whole_building: bool, known_type: bool = False):
        def propose(name: str, scene: SceneGraph, k: int, split: list[tuple[list[str], set[str]]]) -> set[str]:
            room = replace(scene.rooms[k], objects=tuple(visible_objects(scene.rooms[k], split[k][0])), blind=())
            coco = None  # the room's own labels: a single-room scene graph
            if whole_building:
                rooms = zip(scene.rooms, split, strict=True)
                seen = (o for r, (visible, _) in rooms for o in visible_objects(r, visible))
                coco = coco_labelled_probability(o.raw_label or o.label for o in seen)
            nodes = propose_room(
                room, ontology, min_probability=threshold, use_room_type=known_type, coco_probability=coco
            )
            return {b.label for b in nodes}

        return propose

    frequency = {}
    for name in scenes:
        seen = Counter[str]()
        for other, scene in scenes.items():
            if other != name:
                for room in scene.rooms:
                    names = {c for o in room.objects if (c := o.class_name) and c not in NOT_PROPOSED}
                    seen.update(names)
        frequency[name] = [c for c, _ in seen.most_common()]

    def by_frequency(name: str, scene: SceneGraph, k: int, split: list[tuple[list[str], set[str]]]) -> set[str]:
        return set([c for c in frequency[name] if c not in split[k][0]][:2])

    results: dict[str, object] = {"ontology": args.ontology, "seeds": args.seeds, "max_per_room": MAX_PROPOSALS}
    for whole_building in (False, True):
        for threshold in THRESHOLDS:
            key = f"{'whole building' if whole_building else 'single room'}, min_probability {threshold}"
            key += " (default)" if threshold == PROPOSAL_PROBABILITY else ""
            results[key] = run(scenes, by_ontology(threshold, whole_building), args.seeds)
    key = f"single room, room type given, min_probability {PROPOSAL_PROBABILITY} (default)"
    results[key] = run(scenes, by_ontology(PROPOSAL_PROBABILITY, False, known_type=True), args.seeds)
    results["2 most frequent unseen classes (other buildings)"] = run(scenes, by_frequency, args.seeds)
    for key, value in results.items():
        if isinstance(value, dict):
            cells = "  ".join(f"{b} P {v['precision']:.2f} R {v['recall']:.2f} ({v['per_room']}/room)"
                              for b, v in value.items())  # fmt: skip
            print(f"{key}\n    {cells}")
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1) + "\n", "utf-8")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
