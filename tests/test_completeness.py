"""Typed presence claims: the labeller's completeness and the room frequencies (``composition.completeness``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from beliefscene.composition.calibration import calibrate
from beliefscene.composition.completeness import (
    GRID,
    hidden_presence,
    joint_posterior,
    miss_probability,
    room_frequencies,
    shipped_frequencies,
)
from beliefscene.composition.presence import EXPECTED, STATED, aligned_matrix, unseen_presence
from beliefscene.composition.proposals import propose_blind_nodes
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.lab.room_frequencies import frequency_table
from beliefscene.ontology import default_ontology

ONTOLOGY = default_ontology()
RAW = replace(STATED, calibrated=False)
"""The stated claims before the calibration map."""
BEDROOM = room_frequencies(["bedroom"], CLASSES, np.zeros((1, len(CLASSES))))[0]
MISS = miss_probability(np.zeros(len(CLASSES)), 2 / 3)


def _bedroom(*labels: str, type: str | None = "bedroom") -> Room:
    objects = tuple(ObjectNode(f"o{i}", label, (1.0 + 0.3 * i, 1.0, 0.5)) for i, label in enumerate(labels))
    return Room("r", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.6)), type, objects=objects)


def test_the_shipped_frequencies_are_the_generators_current_rules() -> None:
    """The file is derived from the procedural rules: a changed generator must be derived again."""
    assert frequency_table() == shipped_frequencies(), "run beliefscene lab derive-room-frequencies"


def test_frequencies_are_sharper_than_the_blended_ontology_where_rooms_always_hold_a_class() -> None:
    omega = aligned_matrix(ONTOLOGY, CLASSES)
    rows = room_frequencies(list(ONTOLOGY.rooms), CLASSES, omega)
    for room, name in (("bedroom", "bed"), ("bathroom", "toilet"), ("kitchen", "refrigerator")):
        i, j = list(ONTOLOGY.rooms).index(room), CLASSES.index(name)
        assert rows[i, j] >= 0.95 > omega[i, j]
    porch = list(ONTOLOGY.rooms).index("porch")  # the generator makes no porches: Omega's row stands
    np.testing.assert_array_equal(rows[porch], omega[porch])


def test_a_room_showing_all_its_type_holds_is_judged_completely_annotated() -> None:
    expected = BEDROOM[None]
    likely = BEDROOM >= 0.5
    full = joint_posterior(likely, expected, MISS, np.zeros(1))[:, 0]
    bare = joint_posterior(np.zeros(len(CLASSES), bool), expected, MISS, np.zeros(1))[:, 0]
    assert full.sum() == pytest.approx(1.0) and bare.sum() == pytest.approx(1.0)
    assert GRID @ full > 0.7 > 0.3 > GRID @ bare


def test_an_anchor_missing_from_a_well_annotated_room_is_probably_hidden() -> None:
    bed = CLASSES.index("bed")
    many = np.array([name in {"nightstand", "lamp", "curtain", "picture", "window", "door"} for name in CLASSES])
    few = np.array([name == "lamp" for name in CLASSES])
    rich = hidden_presence(many, BEDROOM[None], MISS, np.zeros(1))
    sparse = hidden_presence(few, BEDROOM[None], MISS, np.zeros(1))
    assert rich[bed] > sparse[bed] > 0.0
    never = np.flatnonzero(BEDROOM == 0.0)  # a class the type never holds is never claimed
    assert len(never) and np.all(rich[never] == 0.0)


def test_an_untyped_room_is_judged_its_type_and_its_completeness_together() -> None:
    rooms = list(ONTOLOGY.rooms)
    frequency = room_frequencies(rooms, CLASSES, aligned_matrix(ONTOLOGY, CLASSES))
    shows = np.array([name in {"toilet", "sink", "towel", "mirror", "shower"} for name in CLASSES])
    posterior = joint_posterior(shows, frequency, MISS, np.zeros(len(rooms)))  # [G, T]
    by_type = posterior.sum(axis=0)
    assert by_type.sum() == pytest.approx(1.0)
    assert by_type[rooms.index("bathroom")] + by_type[rooms.index("toilet")] > 0.8
    assert GRID @ posterior.sum(axis=1) > 0.5  # five of a bathroom's classes shown: labelled thoroughly


def test_unseen_presence_of_a_typed_room_uses_the_typed_map_and_the_untyped_stays() -> None:
    room = _bedroom("nightstand", "lamp", "curtain")
    raw = unseen_presence(room, ONTOLOGY, settings=RAW)
    np.testing.assert_allclose(unseen_presence(room, ONTOLOGY), calibrate(raw, typed=True))
    untyped = replace(room, type=None)
    raw_untyped = unseen_presence(untyped, ONTOLOGY, settings=RAW)
    np.testing.assert_allclose(unseen_presence(untyped, ONTOLOGY), calibrate(raw_untyped))
    assert not np.allclose(raw, raw_untyped)


def test_a_typed_bedroom_without_its_bed_proposes_the_bed_with_its_calibrated_probability() -> None:
    room = _bedroom("nightstand", "nightstand", "lamp", "curtain", "picture", "mirror")
    blind = {b.label: b for b in propose_blind_nodes(SceneGraph("b", (room,)), ONTOLOGY).rooms[0].blind}
    assert "bed" in blind
    presence = unseen_presence(room, ONTOLOGY)
    assert blind["bed"].probability == pytest.approx(float(presence[CLASSES.index("bed")]))
    assert "toilet" not in blind and "stove" not in blind


def test_a_sparse_typed_room_is_proposed_what_its_type_expects_stating_the_calibrated_chance() -> None:
    objects = (ObjectNode("o0", "refrigerator", (0.4, 2.6, 0.9)), ObjectNode("o1", "counter", (2.2, 2.7, 0.45)))
    kitchen = Room("k", Bounds((0.0, 0.0, 0.0), (4.0, 3.0, 2.5)), "kitchen", objects=objects)
    blind = {b.label: b for b in propose_blind_nodes(SceneGraph("b", (kitchen,)), ONTOLOGY).rooms[0].blind}
    expected = unseen_presence(kitchen, ONTOLOGY, settings=EXPECTED)
    stated = unseen_presence(kitchen, ONTOLOGY)
    stove = CLASSES.index("stove")
    assert "stove" in blind and expected[stove] >= 0.25  # the type expects one
    assert blind["stove"].probability == pytest.approx(float(stated[stove]))
    assert stated[stove] < expected[stove]  # two objects shown: a sparsely labelled room
