"""The class facts (``core.classes``): one row per class, and the views its readers use."""

from __future__ import annotations

from beliefscene.core.classes import (
    CLASS_HEIGHT_M,
    CLASS_SIZE_M,
    FACTS,
    FIXED_TO_WALL,
    OPENINGS,
    OTHER_CLASSES,
    SUPPORT_CLASSES,
    TABLETOP_HALF_HEIGHT_M,
    WALL_MOUNTED,
)
from beliefscene.core.labels import CLASSES


def test_every_class_has_one_row_in_the_class_order() -> None:
    assert tuple(FACTS) == CLASSES
    assert tuple(CLASS_SIZE_M) == tuple(CLASS_HEIGHT_M) == CLASSES
    assert all(len(facts.size_m) == 3 and min(facts.size_m) > 0 and facts.height_m > 0 for facts in FACTS.values())


def test_the_openings_are_on_the_walls_and_no_support_holds_them() -> None:
    assert {"door", "window"} == OPENINGS
    assert OPENINGS <= WALL_MOUNTED
    assert not OPENINGS & (SUPPORT_CLASSES | set(TABLETOP_HALF_HEIGHT_M) | set(OTHER_CLASSES))


def test_a_shower_stays_on_its_wall_but_its_footprint_is_floor_furniture() -> None:
    """The generator never moves a shower (its head and tray are fixed); placement treats it as floor furniture."""
    assert WALL_MOUNTED | {"shower"} == FIXED_TO_WALL
    assert "shower" not in WALL_MOUNTED


def test_table_top_classes_are_no_supports_and_fit_on_one() -> None:
    assert not set(TABLETOP_HALF_HEIGHT_M) & SUPPORT_CLASSES
    assert all(0 < half <= FACTS[name].size_m[2] for name, half in TABLETOP_HALF_HEIGHT_M.items())
    assert {"table", "counter", "shelf"} <= SUPPORT_CLASSES
    assert set(OTHER_CLASSES) <= set(CLASSES) and len(set(OTHER_CLASSES)) == len(OTHER_CLASSES)
