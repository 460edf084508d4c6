"""Targets outside the 35 classes: ProcTHOR's annotated object types give them room probabilities."""

from __future__ import annotations

import numpy as np
import pytest

from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.ontology import default_ontology
from beliefscene.ontology.annotations import (
    TABLE_ROOMS,
    match_object_type,
    object_table,
    weight_to_presence,
)
from beliefscene.ontology.presence import outside_presence
from beliefscene.ontology.vocabulary import OpenVocabulary


def test_the_object_table_holds_the_annotated_types_in_words() -> None:
    table = object_table()
    assert len(table) > 100 and {"mug", "laptop", "key chain", "teddy bear", "alarm clock"} <= set(table)
    assert all(w.shape == (len(TABLE_ROOMS),) and ((w >= 0) & (w <= 1)).all() and w.any() for w in table.values())
    assert table["mug"][TABLE_ROOMS.index("kitchen")] == 1.0


def test_labels_find_their_type_by_words_case_spaces_and_plurals() -> None:
    assert match_object_type("Mug") == "mug"
    assert match_object_type("key chains") == "key chain"
    assert match_object_type("TeddyBear") == "teddy bear"


@pytest.mark.skipif(not OpenVocabulary().available, reason="the embedding extra is not installed")
def test_a_label_no_type_fits_gets_none_and_a_near_one_its_neighbour() -> None:
    assert match_object_type("flux capacitor") is None
    assert match_object_type("coffee mug") == "mug"


def test_weights_map_to_increasing_presence_read_off_the_ontology() -> None:
    ontology = default_ontology()
    from beliefscene.composition.presence import aligned_matrix
    from beliefscene.core.labels import CLASSES

    levels, probabilities = weight_to_presence(tuple(ontology.rooms), aligned_matrix(ontology, CLASSES))
    assert list(levels) == [0.0, 0.5, 1.0]
    assert np.all(np.diff(probabilities) >= 0) and probabilities[-1] > probabilities[0] + 0.2


def _room(room_id: str, room_type: str | None, x0: float, objects: tuple[ObjectNode, ...] = ()) -> Room:
    return Room(room_id, Bounds((x0, 0.0, 0.0), (x0 + 4.0, 4.0, 2.5)), room_type, objects=objects)


def test_a_mug_is_likelier_in_the_kitchen_and_an_alarm_clock_in_the_bedroom() -> None:
    fridge = (ObjectNode("o1", "refrigerator", (9.0, 1.0, 0.9), (0.7, 0.7, 1.8)),)
    scene = SceneGraph("s", (_room("k", "kitchen", 0.0), _room("b", "bedroom", 4.0), _room("u", None, 8.0, fridge)))
    ontology = default_ontology()
    mug, clock = outside_presence(scene, "mug", ontology), outside_presence(scene, "alarm clock", ontology)
    assert mug is not None and clock is not None
    assert mug[0] > mug[1] and clock[1] > clock[0]
    assert mug[2] > mug[1]  # the untyped room with a refrigerator is probably a kitchen
    assert outside_presence(scene, "flux capacitor", ontology) is None or not OpenVocabulary().available
