"""Blind-node proposals for plain scene graphs: the labeller's vocabulary, room geometry and
objects missed by the robot."""

from __future__ import annotations

import numpy as np
import pytest

from beliefscene.composition.presence import REPEATS, another_probability, room_type_posterior
from beliefscene.composition.proposals import propose_blind_nodes, propose_room
from beliefscene.core.labels import COCO_CLASSES, coco_labelled_probability
from beliefscene.core.room_priors import geometry_log_likelihood, room_type_prior
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.ontology import default_ontology

ONTOLOGY = default_ontology()


def _box(dx: float, dy: float) -> Bounds:
    return Bounds((0.0, 0.0, 0.0), (dx, dy, 2.5))


def test_coco_vocabulary_is_inferred_from_the_labels() -> None:
    assert coco_labelled_probability([]) == 0.5
    one, two = coco_labelled_probability(["bed"]), coco_labelled_probability(["bed", "potted plant"])
    assert 0.5 < one < two < 1.0
    assert coco_labelled_probability(["bed", "Potted  Plant", "bed"]) == two  # distinct labels, case and spacing
    assert coco_labelled_probability(["bed", "pillow"]) == 0.0  # no COCO labeller says pillow
    assert coco_labelled_probability(["dining_table"]) == 0.0  # a class name, not COCO's "dining table"
    assert {"sink", "vase", "dining_table", "sofa"} <= COCO_CLASSES and not {"curtain", "cabinet"} & COCO_CLASSES


def test_a_coco_labelled_room_is_not_given_classes_coco_cannot_name() -> None:
    def proposed(labels: list[str]) -> set[str]:
        objects = tuple(ObjectNode(f"o{i}", label, (1.0, 1.0, 0.5)) for i, label in enumerate(labels))
        room = Room("r", _box(4.0, 4.5), objects=objects)
        return {b.label for b in propose_room(room, ONTOLOGY, min_probability=0.1)}

    coco = proposed(["bed", "tv", "potted plant"])
    assert coco and coco <= COCO_CLASSES
    open_vocabulary = proposed(["bed", "tv", "pillow"])
    assert open_vocabulary - COCO_CLASSES  # nightstand, lamp, curtain, ... are nameable now


def test_room_geometry_and_home_frequencies() -> None:
    types = ["bedroom", "hallway", "toilet", "living_room", "gym"]
    prior = room_type_prior(types)
    assert prior.sum() == pytest.approx(1.0) and prior.argmax() == 0 and prior[-1] == prior.min()
    small, corridor, large = (geometry_log_likelihood(_box(*size), types) for size in ((1.1, 1.6), (1.4, 7.0), (6, 7)))
    assert small.argmax() == 2 and corridor.argmax() == 1 and large.argmax() == 3
    assert np.isfinite(geometry_log_likelihood(_box(0.0, 0.0), types)).all()  # degenerate box clamped
    post = room_type_posterior([], ONTOLOGY, bounds=_box(1.1, 1.6))
    assert ONTOLOGY.rooms[int(post.argmax())] in ("toilet", "closet", "bathroom")


def test_an_expected_class_not_seen_is_less_likely_the_more_of_the_room_was_seen() -> None:
    room = Room("r", _box(2.5, 2.2), objects=(ObjectNode("o", "towel", (1.0, 1.0, 1.0)),))

    def toilet(seen_share: float) -> float:
        nodes = propose_room(room, ONTOLOGY, min_probability=0.0, max_per_room=99, seen_share=seen_share)
        return next(float(b.probability or 0.0) for b in nodes if b.label == "toilet")

    assert toilet(0.0) > toilet(0.5) > toilet(0.9) > 0.0
    with pytest.raises(ValueError, match="seen_share"):
        propose_room(room, ONTOLOGY, seen_share=1.0)
    assert another_probability(0.0) == 0.0 and another_probability(1.0) == pytest.approx(1.0)
    assert another_probability(0.3, 0.9) < another_probability(0.3, 0.5) < another_probability(0.6, 0.5)


def test_a_building_judges_the_vocabulary_from_all_its_rooms() -> None:
    bathroom = Room("a", _box(2.5, 2.2), objects=(ObjectNode("o1", "sink", (1.0, 1.0, 0.9)),))
    bedroom = Room("b", _box(4.0, 4.0), objects=(ObjectNode("o2", "pillow", (1.0, 1.0, 0.6)),))
    alone = {b.label for b in propose_room(bathroom, ONTOLOGY, min_probability=0.05)}
    together = propose_blind_nodes(SceneGraph("s", (bathroom, bedroom)), ONTOLOGY, min_probability=0.05)
    in_building = {b.label for b in together.rooms[0].blind}
    assert alone <= COCO_CLASSES and in_building - COCO_CLASSES  # "pillow" elsewhere: not a COCO labeller


def test_repeats_are_the_training_worlds() -> None:
    from beliefscene.lab.repeats import repeat_shares

    assert repeat_shares() == REPEATS, "the generator changed: run beliefscene lab derive-repeats, update REPEATS"
