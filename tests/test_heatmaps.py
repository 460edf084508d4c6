import math

import numpy as np
import pytest

from beliefscene.core.heatmaps import (
    cell_of,
    expected_occupancy,
    footprint_masks,
    occupancy,
    removed_count,
    room_footprints,
    sampled_occupancy,
)
from beliefscene.core.labels import CLASS_INDEX
from beliefscene.core.scene import Bounds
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


def _footprint_masks_reference(bounds, centres, sizes, yaws, grid):
    """footprint_masks as it was, one room's bounds as Python numbers (before the building-wide call)."""
    n = len(centres)
    (x0, y0, _), (x1, y1, _) = bounds.min, bounds.max
    step = np.arange(grid) + 0.5
    xs, ys = x0 + step * (x1 - x0) / grid, y0 + step * (y1 - y0) / grid
    wx, wy = (x1 - x0) / grid, (y1 - y0) / grid
    cos, sin = np.abs(np.cos(yaws))[:, None, None], np.abs(np.sin(yaws))[:, None, None]
    hx, hy = sizes[:, 0, None, None] / 2, sizes[:, 1, None, None] / 2
    dx = xs[None, None, :] - centres[:, 0, None, None]
    dy = ys[None, :, None] - centres[:, 1, None, None]
    eps = 1e-9
    overlap = (np.abs(dx) < cos * hx + sin * hy + wx / 2 - eps) & (np.abs(dy) < sin * hx + cos * hy + wy / 2 - eps)
    c_raw, s_raw = np.cos(yaws)[:, None, None], np.sin(yaws)[:, None, None]
    du, dv = dx * c_raw + dy * s_raw, -dx * s_raw + dy * c_raw
    overlap &= np.abs(du) < hx + cos * wx / 2 + sin * wy / 2 - eps
    overlap &= np.abs(dv) < hy + sin * wx / 2 + cos * wy / 2 - eps
    cols = np.clip(np.floor((centres[:, 0] - x0) / (x1 - x0) * grid), 0, grid - 1).astype(np.int64)
    rows = np.clip(np.floor((centres[:, 1] - y0) / (y1 - y0) * grid), 0, grid - 1).astype(np.int64)
    overlap[np.arange(n), rows, cols] = True
    return overlap


def _random_rooms(seed: int, count: int = 12):
    from beliefscene.core.scene import ObjectNode, Room

    rng = np.random.default_rng(seed)
    labels = ["bed", "table", "chair", "spaceship", "lamp", "sofa", "fridge"]
    rooms = []
    for i in range(count):
        x0, y0 = float(rng.uniform(-20, 20)), float(rng.integers(-5, 5))  # some integer corners
        w, h = float(rng.choice([4.0, 3.3, 7.1])), float(rng.choice([3, 4.25, 2.9]))
        objects = []
        for j in range(int(rng.integers(0, 7))):
            centre = (x0 + float(rng.uniform(0, w)), y0 + float(rng.uniform(0, h)), 0.5)
            size = None if j % 5 == 4 else (float(rng.uniform(0, 2)), float(rng.uniform(0, 2)), 1.0)
            yaw = float(rng.choice([0.0, 0.3, -1.2, np.pi / 2, float(rng.uniform(-3, 3))]))
            objects.append(ObjectNode(f"o{j}", str(rng.choice(labels)), centre, size, yaw))
        rooms.append(Room(f"r{i}", Bounds((x0, y0, 0.0), (x0 + w, y0 + h, 2.5)), objects=tuple(objects)))
    return rooms


@pytest.mark.parametrize("grid", [8, 16])
def test_building_wide_footprints_equal_room_by_room_footprints(grid: int) -> None:
    from beliefscene.core.heatmaps import scene_footprints

    rooms = _random_rooms(grid)
    room_index, classes, masks = scene_footprints(rooms, grid)
    for r, room in enumerate(rooms):
        expected_classes, expected = room_footprints(room, grid)
        assert np.array_equal(classes[room_index == r], expected_classes)
        assert np.array_equal(masks[room_index == r], expected)
        o = room.objects
        if o:
            args = (np.array([x.position[:2] for x in o]), np.array([x.size[:2] if x.size else (0.0, 0.0) for x in o]),
                    np.array([x.yaw for x in o]))  # fmt: skip
            assert np.array_equal(
                footprint_masks(room.bounds, *args, grid), _footprint_masks_reference(room.bounds, *args, grid)
            )
    assert len(classes) >= 15
    empty = scene_footprints(rooms[:0], grid)
    assert empty[2].shape == (0, grid, grid)


def test_scene_to_batch_equals_room_by_room_rasterisation() -> None:
    from beliefscene.core.labels import CLASSES, map_label
    from beliefscene.core.scene import BlindNode, SceneGraph
    from beliefscene.learning.batch import scene_to_batch

    rooms = [*_random_rooms(3)]
    rooms[0] = type(rooms[0])(rooms[0].id, rooms[0].bounds, objects=rooms[0].objects, blind=(BlindNode("lamp", 2),))
    batch = scene_to_batch(SceneGraph("s", tuple(rooms)), 16)
    for r, room in enumerate(rooms):
        classes, masks = room_footprints(room, 16)
        inputs = np.zeros((len(CLASSES), 16, 16), np.float32)
        if len(classes):
            np.maximum.at(inputs, classes, masks.astype(np.float32))
        observed = np.bincount(classes, minlength=len(CLASSES)).astype(np.float32)
        counts = observed.copy()
        for blind in room.blind:
            label = map_label(blind.label)
            assert label is not None
            counts[CLASS_INDEX[label]] += blind.count
        assert np.array_equal(batch.inputs[r].numpy(), inputs)
        assert np.array_equal(batch.observed[r].numpy(), observed)
        assert np.array_equal(batch.counts[r].numpy(), counts)
