"""``beliefscene lab derive-procthor-table``: the shipped ProcTHOR tables, from the people-written annotations
of AI2-THOR objects.

    beliefscene lab derive-procthor-table [SOURCE] [--out-dir DIR]

Reads ``placement-annotations.json`` (allenai/procthor ``procthor/databases/`` @ 53d5bd4c,
Apache-2.0; never committed itself; default ``procthor/placement-annotations.json`` in the real data
folder, ``lab.common.default_data_dir``) and writes ``resources/procthor/placement.tsv``:
one line per beliefscene class that some annotated object type stands for, with its weight in
ProcTHOR's four room types (the annotation's 0-2 scale divided by 2; the maximum over the object
types mapped to the class) and the object types used. The licence and a notice of origin lie beside
it (``LICENSE``, ``NOTICE``). It also writes ``objects.tsv``: every annotated object type with a room
weight, under its name in words (``TeddyBear`` -> ``teddy bear``): where the things outside the classes
are kept, for searching them (``ontology.annotations.object_weights``).

The mapping below is written by hand. Object types whose weight is 0 in all four rooms (``Sink``,
``Television``, ``Painting``: ProcTHOR places them with their counter, stand or wall, not by these
weights) or unset (``Window``, ``Doorframe``) say nothing and are not used; ``Faucet`` stands for
the sink and ``TVStand`` for the TV instead. Classes without any object type (stove, oven, bathtub,
mirror, cabinet, nightstand, bench, fireplace, picture, window, door) are left out: the provider
does not know them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_write_text
from beliefscene.lab.common import LabParser, default_data_dir, resource_path

SOURCE = "procthor/placement-annotations.json"
"""The annotations, in the real data folder."""
COMMAND = "beliefscene lab derive-procthor-table"

ROOM_KEYS = {
    "kitchen": "inKitchens",
    "living_room": "inLivingRooms",
    "bedroom": "inBedrooms",
    "bathroom": "inBathrooms",
}

TYPE_TO_CLASS: dict[str, str] = {
    "AlarmClock": "clock", "ArmChair": "chair", "Chair": "chair", "Bed": "bed", "Blinds": "curtain",
    "Book": "book", "CoffeeTable": "table", "SideTable": "table", "CounterTop": "counter", "Desk": "desk",
    "DeskLamp": "lamp", "FloorLamp": "lamp", "DiningTable": "dining_table", "Dresser": "chest_of_drawers",
    "Faucet": "sink", "Footstool": "stool", "Ottoman": "stool", "Stool": "stool", "Fridge": "refrigerator",
    "HandTowel": "towel", "Towel": "towel", "HousePlant": "plant", "Microwave": "microwave",
    "Pillow": "cushion", "ShelvingUnit": "shelf", "ShowerCurtain": "shower", "ShowerHead": "shower",
    "Sofa": "sofa", "TVStand": "tv", "Toilet": "toilet", "Vase": "vase",
}  # fmt: skip
"""AI2-THOR object type -> beliefscene class (hand-written; see the module docstring)."""


def derive(data: dict) -> list[tuple[str, list[float], list[str]]]:
    """(class, [kitchen, living_room, bedroom, bathroom] weights in [0, 1], object types) rows."""
    rows: dict[str, tuple[list[float], list[str]]] = {}
    for kind, name in TYPE_TO_CLASS.items():
        weights = [data[key].get(kind) for key in ROOM_KEYS.values()]
        if any(w is None for w in weights) or not any(weights):
            continue
        values, kinds = rows.setdefault(name, ([0.0] * len(ROOM_KEYS), []))
        for i, w in enumerate(weights):
            values[i] = max(values[i], float(w) / 2.0)
        kinds.append(kind)
    return [(name, values, kinds) for name, (values, kinds) in sorted(rows.items())]


def words(kind: str) -> str:
    """``TeddyBear`` -> ``teddy bear``, ``TVStand`` -> ``tv stand``, ``CD`` -> ``cd``."""
    out, previous = "", ""
    for i, ch in enumerate(kind):
        following = kind[i + 1] if i + 1 < len(kind) else ""
        if ch.isupper() and out and (previous.islower() or (following.islower() and previous.isupper())):
            out += " "
        out += ch.lower()
        previous = ch
    return out


def derive_objects(data: dict) -> list[tuple[str, str, list[float]]]:
    """(object type, its words, [kitchen, living_room, bedroom, bathroom] weights in [0, 1]) of every
    annotated type with a weight set in all four rooms and above 0 in one: the rooms where things outside
    the classes are kept (a mug, a laptop, a key chain)."""
    rows = []
    for kind in sorted(data[ROOM_KEYS["kitchen"]]):
        weights = [data[key].get(kind) for key in ROOM_KEYS.values()]
        if all(w is not None for w in weights) and any(weights):
            rows.append((kind, words(kind), [float(w) / 2.0 for w in weights]))
    return rows


def tables(data: dict[str, Any]) -> dict[str, str]:
    """File name -> text of ``placement.tsv`` (the classes) and ``objects.tsv`` (every annotated object type)."""
    origin = (
        "# Derived from allenai/procthor procthor/databases/placement-annotations.json @ 53d5bd4c (Apache-2.0,"
        f" see LICENSE and NOTICE) by {COMMAND}"
    )
    lines = [
        origin,
        "# weight = annotated room weight (0-2) / 2, maximum over the object types of the class",
        "class\t" + "\t".join(ROOM_KEYS) + "\tobject_types",
    ]
    for name, values, kinds in derive(data):
        lines.append(name + "\t" + "\t".join(f"{v:g}" for v in values) + "\t" + ",".join(kinds))
    objects = [
        origin,
        "# weight = annotated room weight (0-2) / 2 of every object type with a weight in some room",
        "object_type\twords\t" + "\t".join(ROOM_KEYS),
    ]
    for kind, name, values in derive_objects(data):
        objects.append(f"{kind}\t{name}\t" + "\t".join(f"{v:g}" for v in values))
    return {"placement.tsv": "\n".join(lines) + "\n", "objects.tsv": "\n".join(objects) + "\n"}


def main(argv: Sequence[str] | None = None) -> int:
    parser = LabParser("derive-procthor-table", __doc__)
    parser.add_argument("source", nargs="?", help=f"the annotations (default: {SOURCE} in the real data folder)")
    parser.add_argument("--out-dir", default=str(resource_path("procthor")), help="default: the shipped procthor/")
    args = parser.parse_args(argv)
    source = Path(args.source) if args.source else default_data_dir() / SOURCE
    try:
        data = json.loads(source.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BeliefSceneError(f"cannot read the annotations ({exc})", source) from None
    for name, text in tables(data).items():
        path = Path(args.out_dir) / name
        atomic_write_text(path, text)
        print(f"wrote {path}: {text.count(chr(10)) - 3} rows")
    return 0
