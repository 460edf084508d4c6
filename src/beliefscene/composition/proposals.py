"""Blind-node proposals: the classes a plain 3D scene graph's room probably holds, unseen, as blind nodes.

``propose_blind_nodes`` turns a plain scene graph into a BSG; the probabilities it reads and states are
``presence``'s (``docs/composition.md`` section 3).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.presence import (
    EXPECTED,
    REPEATS,
    SEEN_SHARE,
    STATED,
    OntologyLike,
    aligned_matrix,
    unseen_presence,
)
from beliefscene.core.classes import OPENINGS
from beliefscene.core.labels import CLASSES, coco_labelled_probability
from beliefscene.core.scene import BlindNode, Room, SceneGraph

PROPOSAL_PROBABILITY = 0.25
"""Propose a class when the probability that one is there, unseen, reaches this. Chosen as the
threshold (0.05 steps) of the largest F1 on the procedural validation split of the 3 000-building
dataset (``python scripts/eval_proposals.py DATA --split val --thresholds ...``), no real data."""

MAX_PROPOSALS = 4
"""At most this many proposed classes per room (the most probable)."""

COMPANIONS: dict[tuple[str, str], int] = {
    ("dining_table", "chair"): 4, ("table", "chair"): 2, ("desk", "chair"): 1, ("bed", "nightstand"): 2,
    ("sofa", "cushion"): 2,
}  # fmt: skip
"""Expected count of a class per observed anchor object (e.g. 4 chairs per dining table): a class
seen fewer times than that is proposed for the missing instances."""

NOT_PROPOSED = OPENINGS
"""Never proposed: the openings (``classes.OPENINGS``), structure, not objects a robot searches for."""


def propose_room(
    room: Room,
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    min_probability: float = PROPOSAL_PROBABILITY,
    max_per_room: int = MAX_PROPOSALS,
    use_room_type: bool = True,
    omega: NDArray[np.float64] | None = None,
    coco_probability: float | None = None,
    seen_share: float = SEEN_SHARE,
) -> tuple[BlindNode, ...]:
    """Blind nodes (unplaced, with ``probability``) proposed for one room; see ``propose_blind_nodes``
    (``omega``: as for ``presence.room_type_posterior``; ``coco_probability``: P(the scene is labelled with
    COCO names), by default ``labels.coco_labelled_probability`` of the room's own labels)."""
    counts = Counter(c for o in room.objects if (c := o.class_name) is not None)
    blinded: Counter[str] = Counter()
    for b in room.blind:
        if (c := b.class_name) is not None:
            blinded[c] += b.count
    # what the room's type leads one to expect chooses and ranks; each proposal states the calibrated claim
    expecting = replace(EXPECTED, use_room_type=use_room_type, seen_share=seen_share)
    stating = replace(STATED, use_room_type=use_room_type, seen_share=seen_share)
    expected = unseen_presence(room, ontology, classes, expecting, omega, coco_probability)
    stated = unseen_presence(room, ontology, classes, stating, omega, coco_probability)
    expectation = {name: float(expected[j]) for j, name in enumerate(classes)}
    missing: dict[str, int] = {}
    for name in classes:
        wanted = name not in NOT_PROPOSED and not blinded.get(name) and expectation[name] >= min_probability
        if wanted and (name not in counts or name in REPEATS):
            missing[name] = 1
    for (anchor, companion), per_anchor in COMPANIONS.items():
        if counts.get(anchor) and companion in classes and companion not in NOT_PROPOSED:
            short = per_anchor * counts[anchor] - counts.get(companion, 0) - blinded.get(companion, 0)
            if short > 0 and (companion in counts or expectation[companion] >= min_probability):
                missing[companion] = max(missing.get(companion, 0), short)
    ranked = sorted(missing, key=lambda name: (-expectation[name], name))[:max_per_room]
    index = {name: j for j, name in enumerate(classes)}
    return tuple(BlindNode(label=n, count=missing[n], probability=float(stated[index[n]])) for n in ranked)


def propose_blind_nodes(
    scene: SceneGraph,
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    min_probability: float = PROPOSAL_PROBABILITY,
    max_per_room: int = MAX_PROPOSALS,
    use_room_type: bool = True,
) -> SceneGraph:
    """A BSG from a plain 3D scene graph: every room gains proposed blind nodes (appended after any it has).

    Rule per room (``docs/composition.md`` section 3): the room-type posterior
    (``room_type_posterior``: the room's ``type`` when ``use_room_type`` and the ontology knows it,
    else home frequencies, the room's box, the classes seen and those not seen) gives each class not
    seen the probability ``p_c`` that one is there, missed (``SEEN_SHARE`` of the objects taken as
    seen); classes no COCO name maps to are weighted by the chance that the scene's labeller is not
    a COCO one (``labels.coco_labelled_probability`` of every object label of the scene). Proposed:
    every such class with ``p_c >= min_probability`` (count 1), one more of a seen class that comes
    in sets (``another_probability`` of its ``REPEATS`` share), and companions seen fewer times than
    ``COMPANIONS`` expects (count = the shortfall); the ``max_per_room`` most probable. The rule reads
    ``p_c`` raw, the labeller taken as complete (what the room's type leads one to expect); each
    proposal states as ``probability`` the calibrated ``unseen_presence`` (with the labeller's
    completeness judged from the room: possibly below ``min_probability`` where the room shows little of
    what its type holds). Classes the room already has as blind nodes are not proposed; doors and
    windows never are.
    """
    omega = aligned_matrix(ontology, classes)  # once for all rooms
    coco = coco_labelled_probability(o.raw_label or o.label for room in scene.rooms for o in room.objects)
    rooms = tuple(
        replace(
            room,
            blind=room.blind
            + propose_room(
                room, ontology, classes, min_probability, max_per_room, use_room_type, omega, coco_probability=coco
            ),
        )
        for room in scene.rooms
    )
    return replace(scene, rooms=rooms)
