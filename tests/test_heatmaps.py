import math

import numpy as np
import pytest

from beliefscene.heatmaps import (
    cell_of,
    expected_occupancy,
    footprint_masks,
    occupancy,
    removed_count,
    room_footprints,
    sampled_occupancy,
)
from beliefscene.labels import CLASS_INDEX
from beliefscene.scene import Bounds
from scenes import bedroom

BOX = Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 3.0))  # 16 x 16 cells of 0.25 m


def test_axis_aligned_footprint_covers_exactly_the_overlapped_cells() -> None:
    masks = footprint_masks(BOX, np.array([[1.0, 2.0]]), np.array([[1.0, 0.5]]), np.array([0.0]), 16)
    rows, cols = np.nonzero(masks[0])
    assert (rows.min(), rows.max()) == (7, 8)  # y in [1.75, 2.25] -> rows 7..8
    assert (cols.min(), cols.max()) == (2, 5)  # x in [0.5, 1.5] -> cols 2..5
    assert masks[0].sum() == 8


def test_rotation_by_ninety_degrees_swaps_extents() -> None:
    centre, size = np.array([[2.0, 2.0]]), np.array([[2.0, 0.5]])
    flat = footprint_masks(BOX, centre, size, np.array([0.0]), 16)[0]
    turned = footprint_masks(BOX, centre, size, np.array([math.pi / 2]), 16)[0]
    assert np.array_equal(flat.T, turned)


def test_diagonal_rotation_is_not_the_bounding_box() -> None:
    mask = footprint_masks(BOX, np.array([[2.0, 2.0]]), np.array([[2.5, 0.3]]), np.array([math.pi / 4]), 16)[0]
    assert mask[8, 8] and mask[11, 11] and mask[4, 4]
    assert not mask[11, 4] and not mask[4, 11]  # off-diagonal corners of the AABB stay empty


def test_point_object_occupies_its_cell_and_positions_clamp() -> None:
    masks = footprint_masks(BOX, np.array([[0.3, 3.99], [9.0, -1.0]]), np.zeros((2, 2)), np.zeros(2), 16)
    assert masks[0].sum() == 1 and masks[0][15, 1]
    assert masks[1][0, 15]
    assert cell_of(BOX, 16, 0.3, 3.99) == (15, 1)


def test_room_footprints_skip_unknown_labels() -> None:
    classes, masks = room_footprints(bedroom(), 16)
    assert len(classes) == 5  # the "spaceship" is ignored by the model
    assert CLASS_INDEX["bed"] in classes and masks.shape == (5, 16, 16)


def test_expected_occupancy_matches_many_augmented_copies() -> None:
    classes, masks = room_footprints(bedroom(), 16)
    exact = expected_occupancy(classes, masks, 35)
    sampled = sampled_occupancy(classes, masks, 35, copies=4000, rng=np.random.default_rng(0))
    assert np.abs(exact - sampled).max() < 0.04
    # 5 objects, floor(25 %) = 1 deleted: a cell with one object survives with probability 4/5
    assert exact[CLASS_INDEX["bed"]].max() == pytest.approx(0.8)
    assert np.array_equal(exact > 0, occupancy(classes, masks, 35) > 0)


def test_removed_count_is_a_quarter_rounded_down() -> None:
    assert [removed_count(n) for n in (1, 3, 4, 8, 9)] == [0, 0, 1, 2, 2]
