"""How good are the blind-node proposals for plain 3D scene graphs? Precision and recall of
``composition.propose_room`` against the hidden objects of a dataset split.

    python scripts/eval_proposals.py DATA [--split test] [--ontology shipped|data|FILE] [--known-type]

A proposal is right when its class is among the room's hidden objects' classes; recall is over
(room sample, hidden class) pairs. ``--ontology data`` uses the co-occurrence ontology of the
dataset's training split instead of the shipped LLM ontology. Baseline: the two classes most often
present in training rooms that the room does not show.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np

from beliefscene.composition.proposals import PROPOSAL_PROBABILITY, propose_room
from beliefscene.core.labels import CLASSES, coco_labelled_probability
from beliefscene.core.scene import Bounds, ObjectNode, Room
from beliefscene.data.dataset import HeatmapDataset, load_dataset
from beliefscene.ontology import cooccurrence_ontology, default_ontology, load_ontology


def _room(dataset: HeatmapDataset, room: int, visible: list[int], known_type: bool) -> Room:
    """The room as a plain scene-graph room holding its visible objects (positions do not matter here)."""
    b = dataset.arrays["room_bounds"][room]
    objects = tuple(ObjectNode(f"o{i}", CLASSES[c], (float(b[0]), float(b[1]), 0.0)) for i, c in enumerate(visible))
    t = int(dataset.arrays["room_type"][room])
    room_type = dataset.meta["room_types"][t] if known_type and t >= 0 else None
    return Room(str(room), Bounds(tuple(map(float, b[:3])), tuple(map(float, b[3:]))), type=room_type, objects=objects)  # type: ignore[arg-type]


def evaluate(dataset: HeatmapDataset, split: str, propose) -> dict[str, float]:
    a = dataset.arrays
    right = proposed = pairs = found = rooms = 0
    for sample in dataset.split_samples(split):
        hidden = set(dataset.sample_hidden(int(sample)).tolist())
        rooms_of = dataset.building_rooms(int(a["sample_building"][sample]))
        start, stop = int(a["room_object_start"][rooms_of[0]]), int(a["room_object_start"][rooms_of[-1] + 1])
        coco = coco_labelled_probability(
            CLASSES[int(a["object_class"][i])] for i in range(start, stop) if i not in hidden
        )
        for room in rooms_of:
            objects = range(int(a["room_object_start"][room]), int(a["room_object_start"][room + 1]))
            visible = [int(a["object_class"][i]) for i in objects if i not in hidden]
            hidden_classes = Counter(int(a["object_class"][i]) for i in objects if i in hidden)
            guess = propose(room, visible, coco)
            rooms += 1
            proposed += len(guess)
            right += len(guess & set(hidden_classes))
            pairs += len(hidden_classes)
            found += len(set(hidden_classes) & guess)
    return {
        "proposals_per_room": proposed / rooms,
        "precision": right / max(proposed, 1),
        "recall": found / max(pairs, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("data")
    parser.add_argument("--split", default="test")
    parser.add_argument("--ontology", default="shipped")
    parser.add_argument("--known-type", action="store_true", help="give the proposer the room types")
    parser.add_argument("--thresholds", type=float, nargs="+", default=[PROPOSAL_PROBABILITY])
    args = parser.parse_args()
    dataset = load_dataset(args.data)
    a = dataset.arrays
    train_rooms = np.concatenate(
        [np.asarray(dataset.building_rooms(int(b))) for b in np.flatnonzero(a["building_split"] == 0)]
    )
    if args.ontology == "shipped":
        ontology = default_ontology()
    elif args.ontology == "data":
        names = dataset.meta["room_types"]
        types = [names[t] if t >= 0 else None for t in a["room_type"][train_rooms]]
        ontology = cooccurrence_ontology(types, a["room_counts"][train_rooms])
    else:
        ontology = load_ontology(args.ontology)
    frequency = (a["room_counts"][train_rooms] > 0).mean(axis=0)
    order = [int(c) for c in np.argsort(-frequency) if CLASSES[c] not in ("door", "window")]

    def by_ontology(threshold: float):
        def propose(room: int, visible: list[int], coco: float) -> set[int]:
            plain = _room(dataset, room, visible, args.known_type)
            nodes = propose_room(plain, ontology, min_probability=threshold, coco_probability=coco)
            return {CLASSES.index(n.label) for n in nodes}

        return propose

    def by_frequency(room: int, visible: list[int], coco: float) -> set[int]:
        return set([c for c in order if c not in visible][:2])

    kind = f"{args.ontology}, room type {'known' if args.known_type else 'inferred'}"
    results = {
        f"ontology ({kind}), min_probability {t}": evaluate(dataset, args.split, by_ontology(t))
        for t in args.thresholds
    }
    results["2 most frequent unseen classes"] = evaluate(dataset, args.split, by_frequency)
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
