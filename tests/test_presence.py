"""Presence settings (``composition.presence.PresenceSettings``): the named settings and what they refuse."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from beliefscene.composition.presence import (
    EXPECTED,
    SEARCHED,
    STATED,
    PresenceSettings,
    presence_table,
    unseen_presence,
)
from beliefscene.core.labels import CLASSES, coco_labelled_probability
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.ontology import default_ontology

ONTOLOGY = default_ontology()
ROOM = Room(
    "k",
    Bounds((0.0, 0.0, 0.0), (4.0, 3.0, 2.5)),
    None,
    objects=(ObjectNode("o0", "refrigerator", (0.4, 2.6, 0.9)), ObjectNode("o1", "sink", (2.2, 2.7, 0.85))),
)


@pytest.mark.parametrize(
    "settings",
    [
        {"seen_share": 1.0},
        {"seen_share": -0.1},
        {"instances": "every"},  # a judged labeller counts what it can name
        {"labeller": "complete"},  # complete claims have no calibration map
        {"labeller": "guessed", "calibrated": False},
    ],
)
def test_settings_that_mean_nothing_are_refused(settings: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        PresenceSettings(**settings)  # type: ignore[arg-type]


def test_the_three_named_settings_claim_differently_for_an_unseen_class() -> None:
    stove = CLASSES.index("stove")
    claims = [unseen_presence(ROOM, ONTOLOGY, CLASSES, s)[stove] for s in (STATED, EXPECTED, SEARCHED)]
    assert len(set(claims)) == 3 and all(0.0 < p < 1.0 for p in claims)
    # every instance counts at least as much as the nameable ones, with the labeller taken as complete
    assert claims[2] >= claims[1]


def test_a_seen_class_claims_another_one_in_every_setting() -> None:
    refrigerator = CLASSES.index("refrigerator")  # no REPEATS share: no second refrigerator
    for settings in (STATED, replace(STATED, calibrated=False), EXPECTED, SEARCHED):
        assert unseen_presence(ROOM, ONTOLOGY, CLASSES, settings)[refrigerator] == 0.0


def test_the_presence_table_is_the_searched_claims_of_every_room() -> None:
    table = presence_table(SceneGraph("b", (ROOM, replace(ROOM, id="k2", type="kitchen"))), ONTOLOGY)
    assert table.shape == (2, len(CLASSES))
    coco = coco_labelled_probability(["refrigerator", "sink"] * 2)  # the labeller judged from the building's labels
    np.testing.assert_array_equal(table[0], unseen_presence(ROOM, ONTOLOGY, CLASSES, SEARCHED, coco_probability=coco))
    assert not np.array_equal(table[0], table[1])  # the second room's type is given
