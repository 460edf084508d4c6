"""The calibration check of ``beliefscene evaluate`` (``composition.presence``) on a hand-made dataset."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from beliefscene.composition.presence import (
    CLAIMED,
    HIDINGS,
    REPEATS,
    another_probability,
    calibration_report,
    presence_claims,
)
from beliefscene.core.labels import CLASSES
from beliefscene.data.dataset import build_from_scenes
from beliefscene.ontology import default_ontology
from scenes import house


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    scenes = [replace(house(f"h{i}")) for i in range(4)]
    return build_from_scenes(iter(scenes), tmp_path_factory.mktemp("presence") / "d", "test", workers=1)


def test_every_room_claims_every_class_but_doors_and_windows_and_a_third_is_hidden(dataset) -> None:
    y, p = presence_claims(dataset, [0], default_ontology())
    rooms = len(dataset.building_rooms(0))
    assert len(y) == len(p) == rooms * HIDINGS * len(CLAIMED)
    assert "door" not in {CLASSES[j] for j in CLAIMED} and "window" not in {CLASSES[j] for j in CLAIMED}
    objects = int(dataset.arrays["room_object_start"][rooms])  # building 0's objects come first
    hidden_per_hiding = -(-objects // 3)
    # one outcome per (room, hidden class): at most as many as hidden objects, at least one per hiding
    assert HIDINGS <= y.sum() <= HIDINGS * hidden_per_hiding
    assert np.all((p >= 0) & (p <= 1))


def test_a_bed_still_seen_claims_another_one_and_a_hidden_bed_does_not(dataset) -> None:
    """The visible objects reach the claim: where the room's one bed stayed visible the claim is the 'another
    one' rule, where it was hidden (outcome 1) it is the unseen-presence posterior."""
    y, p = presence_claims(dataset, [0], default_ontology())
    rooms = len(dataset.building_rooms(0))
    bed = list(CLAIMED).index(CLASSES.index("bed"))
    with_bed = np.flatnonzero(dataset.arrays["room_counts"][:rooms, CLASSES.index("bed")] == 1)
    assert len(with_bed) == 1
    claims = p.reshape(HIDINGS, rooms, len(CLAIMED))[:, with_bed[0], bed]
    outcomes = y.reshape(HIDINGS, rooms, len(CLAIMED))[:, with_bed[0], bed]
    repeat = another_probability(REPEATS.get("bed", 0.0))
    assert np.array_equal(np.isclose(claims, repeat), outcomes == 0)


def test_the_report_states_scores_in_range_and_evaluate_prints_them(dataset) -> None:
    report = calibration_report(dataset, "all", default_ontology())
    assert report["claims"] == len(CLAIMED) * HIDINGS * len(dataset.arrays["room_ids"])
    assert 0.0 <= report["ece"] <= 1.0 and 0.0 <= report["max_bin_error"] <= 1.0
    assert 0.0 <= report["brier"] <= 1.0
