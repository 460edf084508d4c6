"""``beliefscene lab derive-repeats``: ``composition.REPEATS``, from the procedural world the model is trained on
(prints it).

For every class: among the rooms of ``--buildings`` procedural buildings, domain-randomised as the
training data is (``dataset.procedural_building``: sparse annotation, clusters of books, chairs and
plants), that hold at least one object of the class, the share that hold two or more (chairs in
rows, pairs of nightstands; curtains counted per window, see ``PANELS_PER_WINDOW``). No
real data is read: real buildings only evaluate the rule (``scripts/proposals_real.py``).

    beliefscene lab derive-repeats [--buildings 400] [--seed 123]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from beliefscene.composition.proposals import NOT_PROPOSED
from beliefscene.core.labels import CLASSES
from beliefscene.data.dataset import procedural_building
from beliefscene.lab.common import LabParser
from beliefscene.ontology import scene_room_counts

MIN_ROOMS = 100
"""Classes present in fewer rooms than this are left out (the share would be noise)."""

PANELS_PER_WINDOW = {"curtain": 2}
"""The generator hangs a pair of curtain panels at each window (``openings.add_curtains``); people
annotating scans name one curtain per window, so curtains are counted per window."""


def repeat_shares(buildings: int = 400, seed: int = 123) -> dict[str, float]:
    """Class -> share (2 decimals) of the rooms holding the class that hold two or more; classes in
    fewer than ``MIN_ROOMS`` rooms, doors, windows and zero shares left out."""
    present, repeated = np.zeros(len(CLASSES), np.int64), np.zeros(len(CLASSES), np.int64)
    for index in range(buildings):
        _, counts = scene_room_counts(procedural_building(index, seed))  # [rooms, classes]
        for name, panels in PANELS_PER_WINDOW.items():
            counts[:, CLASSES.index(name)] = -(-counts[:, CLASSES.index(name)] // panels)
        present += (counts >= 1).sum(axis=0)
        repeated += (counts >= 2).sum(axis=0)
    return {
        name: share
        for name, rooms, twice in sorted(zip(CLASSES, present, repeated, strict=True))
        if rooms >= MIN_ROOMS and name not in NOT_PROPOSED and (share := round(twice / rooms, 2)) > 0
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = LabParser("derive-repeats", __doc__)
    parser.add_argument("--buildings", type=int, default=400)
    parser.add_argument("--seed", type=int, default=123)
    args = parser.parse_args(argv)
    shares = repeat_shares(args.buildings, args.seed)
    print("REPEATS: dict[str, float] = {")
    print("    " + ", ".join(f'"{name}": {share}' for name, share in shares.items()))
    print("}")
    return 0
