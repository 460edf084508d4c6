"""Room beliefs of the building search: the proposal evidence pooled with ProcTHOR's annotations."""

from __future__ import annotations

import numpy as np
import pytest

from beliefscene.composition.presence import presence_table
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import Bounds, Room, SceneGraph
from beliefscene.navigation.beliefs import presence_probabilities
from beliefscene.ontology import default_ontology
from beliefscene.ontology.annotations import placement_table
from beliefscene.ontology.presence import annotated_presence, pooled, room_presence


def _rooms(*types: str | None) -> SceneGraph:
    rooms = tuple(
        Room(f"r{i}", Bounds((4.0 * i, 0.0, 0.0), (4.0 * i + 4.0, 4.0, 2.5)), kind) for i, kind in enumerate(types)
    )
    return SceneGraph("b", rooms, source="test")


def test_pooling_by_hand() -> None:
    evidence = np.array([0.2, 0.2, 0.2])
    annotated = np.array([0.5, 0.25, 0.1])
    out = pooled(evidence, annotated, hedge=0.25)
    odds = 0.25 * np.array([3.0, 1.0, 1.0 / 9.0 * 3.0])  # odds(0.2) * odds(a) / odds(0.25)
    np.testing.assert_allclose(out, odds / (1 + odds))
    assert out[1] == pytest.approx(0.2)  # the hedge itself leaves the evidence as it is


def test_pooling_keeps_probabilities_inside_zero_and_one() -> None:
    out = pooled(np.array([0.0, 1.0, 0.5]), np.array([1.0, 0.0, 0.999999]), hedge=0.3)
    assert np.all((out > 0) & (out < 1))


def test_a_microwave_is_sought_in_the_kitchen_more_sharply_than_the_evidence_says() -> None:
    scene, ontology = _rooms("kitchen", "bathroom", "bedroom", "garage"), default_ontology()
    evidence = presence_table(scene, ontology, CLASSES)[:, CLASSES.index("microwave")]
    q = presence_probabilities(scene, "microwave", ontology)
    assert q[0] > evidence[0] and q[1] < evidence[1] and q[2] < evidence[2]
    assert q[0] / q[1] > evidence[0] / evidence[1]
    names, weights = placement_table()
    _annotated, hedge = annotated_presence(scene, weights[names.index("microwave")], ontology)
    assert q[3] == pytest.approx(pooled(evidence[3:], np.array([hedge]), hedge)[0])  # no annotated garage


def test_a_class_the_annotations_lack_keeps_the_evidence() -> None:
    scene, ontology = _rooms("kitchen", "bathroom"), default_ontology()
    names, _weights = placement_table()
    lacking = next(c for c in CLASSES if c not in names and c not in ("door", "window"))
    evidence = presence_table(scene, ontology, CLASSES)[:, CLASSES.index(lacking)]
    np.testing.assert_allclose(presence_probabilities(scene, lacking, ontology), evidence)


def test_a_class_the_room_shows_keeps_the_evidence_of_another_one() -> None:
    from beliefscene.core.scene import ObjectNode

    ontology = default_ontology()
    kitchen = Room("k", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)), "kitchen",
                   objects=(ObjectNode("o1", "microwave", (1.0, 1.0, 1.0)),))  # fmt: skip
    scene = SceneGraph("b", (kitchen, *_rooms("bathroom").rooms), source="test")
    table = room_presence(scene, ontology, CLASSES)
    evidence = presence_table(scene, ontology, CLASSES)
    j = CLASSES.index("microwave")
    assert table.shape == (2, len(CLASSES))
    assert table[0, j] == pytest.approx(evidence[0, j]) and table[1, j] < evidence[1, j]
