"""How well the presence probabilities a user reads are calibrated, on the rooms of a dataset split.

The claim is ``composition.placement.unseen_presence`` (what ``propose_room`` and the building search
read: P(at least one unseen instance of the class is in the room | what the room shows)), as the tool
states it (calibrated where the room type is inferred). Protocol (``docs/composition.md``, issue 20):
in every building of the split, for each of ``HIDINGS`` seeded hidings, a third of its objects (of a
known class) is hidden; every room, holding only its visible objects, claims for every class but doors
and windows; the outcome is 1 when a hidden object of that class is in the room. The room type is used
where the dataset stores one (as the tool would). Scores: ``composition.calibration``'s expected
calibration error (claims >= 0.1, 10 bins), largest bin error (bins of >= 100 claims) and Brier score.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.calibration import brier_score, expected_calibration_error, max_bin_error
from beliefscene.composition.placement import NOT_PROPOSED, OntologyLike, aligned_matrix, unseen_presence
from beliefscene.core.labels import CLASSES, ROOM_TYPES, coco_labelled_probability
from beliefscene.core.scene import Bounds, ObjectNode, Room
from beliefscene.data.dataset import HeatmapDataset

HIDINGS = 2
"""Seeded hidings per building."""
CLAIMED = np.array([j for j, name in enumerate(CLASSES) if name not in NOT_PROPOSED])
"""The classes claimed for (doors and windows are structure, never proposed)."""


def _vec3(values: NDArray[np.float32]) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def _room(dataset: HeatmapDataset, index: int, classes: Iterable[int]) -> Room:
    """Room ``index`` of the dataset holding one object per class index in ``classes`` (at its centre: the
    claims read labels, the room type and the box, not positions)."""
    box = Bounds(_vec3(dataset.arrays["room_bounds"][index, :3]), _vec3(dataset.arrays["room_bounds"][index, 3:]))
    centre = _vec3((np.asarray(box.min) + np.asarray(box.max)) / 2)
    kind = int(dataset.arrays["room_type"][index])
    objects = tuple(ObjectNode(f"o{k}", CLASSES[int(c)], centre) for k, c in enumerate(classes))
    room_type = ROOM_TYPES[kind] if kind >= 0 else None
    return Room(str(dataset.arrays["room_ids"][index]), box, room_type, objects=objects)


def presence_claims(
    dataset: HeatmapDataset, buildings: Iterable[int], ontology: OntologyLike, hidings: int = HIDINGS
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(outcomes, claims) ``[n]`` each over every room, hiding and claimed class of ``buildings``."""
    omega = aligned_matrix(ontology, CLASSES)
    object_start, object_class = dataset.arrays["room_object_start"], dataset.arrays["object_class"]
    outcomes, claims = [], []
    for building in buildings:
        rooms = dataset.building_rooms(int(building))
        first, last = int(object_start[rooms.start]), int(object_start[rooms.stop])
        for hiding in range(hidings):
            rng = np.random.default_rng([int(building), hiding])
            hidden = np.zeros(last - first, bool)
            hidden[rng.choice(last - first, -(-(last - first) // 3), replace=False)] = True
            coco = coco_labelled_probability(CLASSES[c] for c in object_class[first:last][~hidden])
            for index in rooms:
                lo, hi = int(object_start[index]) - first, int(object_start[index + 1]) - first
                kinds, gone = object_class[first + lo : first + hi], hidden[lo:hi]
                room = _room(dataset, index, kinds[~gone])
                claims.append(unseen_presence(room, ontology, CLASSES, True, omega, coco)[CLAIMED])
                outcomes.append(np.isin(CLAIMED, kinds[gone]).astype(np.float64))
    if not claims:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(outcomes), np.concatenate(claims)


def calibration_report(dataset: HeatmapDataset, split: str, ontology: OntologyLike) -> dict[str, Any]:
    """The ``calibration`` entry of the evaluation report: ECE, largest bin error, Brier score and the number
    of claims (and of claims >= 0.1) on the buildings of ``split``."""
    samples = dataset.split_samples(split)
    buildings = np.unique(dataset.arrays["sample_building"][samples])
    y, p = presence_claims(dataset, buildings, ontology)
    if len(p) == 0:
        return {"claims": 0}
    return {
        "protocol": f"a third of each building's objects hidden ({HIDINGS} seeded hidings); unseen_presence claims",
        "claims": len(p),
        "claims_from_0.1": int(np.sum(p >= 0.1)),
        "ece": expected_calibration_error(y, p),
        "max_bin_error": max_bin_error(y, p),
        "brier": brier_score(y, p),
    }
