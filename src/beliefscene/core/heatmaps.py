"""Heatmap grids over a room: footprint rasterisation, occupancy and augmented ground truth.

Grid convention (stated once): each room has an S x S grid over its axis-aligned XY bounds; cell
``[row, col]`` has row following y and col following x, origin at (x_min, y_min). Heatmaps are
always shaped ``[rooms, classes, S, S]`` (or ``[classes, S, S]`` for one room), values in [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.grid import DEFAULT_GRID
from beliefscene.core.labels import CLASS_INDEX
from beliefscene.core.scene import Bounds, ObjectNode, Room

REMOVED_FRACTION = 0.25
"""Augmentation deletes floor(25 %) of a room's objects per copy (rooms of 1-3 objects keep all)."""

BoolMasks = NDArray[np.bool_]
"""Object footprints ``[objects, S, S]``."""


def cell_centres(bounds: Bounds, grid: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centres of the cells in metres: ``xs[col]``, ``ys[row]``, each of length S."""
    (x0, y0, _), (x1, y1, _) = bounds.min, bounds.max
    step = np.arange(grid) + 0.5
    return x0 + step * (x1 - x0) / grid, y0 + step * (y1 - y0) / grid


def cell_of(bounds: Bounds, grid: int, x: float, y: float) -> tuple[int, int]:
    """The ``(row, col)`` cell containing point (x, y), clamped to the grid."""
    (x0, y0, _), (x1, y1, _) = bounds.min, bounds.max
    col = int(np.clip(math.floor((x - x0) / (x1 - x0) * grid), 0, grid - 1))
    row = int(np.clip(math.floor((y - y0) / (y1 - y0) * grid), 0, grid - 1))
    return row, col


def footprint_masks(
    bounds: Bounds,
    centres: NDArray[np.float64],
    sizes: NDArray[np.float64],
    yaws: NDArray[np.float64],
    grid: int = DEFAULT_GRID,
) -> BoolMasks:
    """Cells overlapped by oriented XY rectangles (exact separating-axis test), vectorised.

    ``centres`` ``[n, 2]`` and ``sizes`` ``[n, 2]`` (full extents, metres; 0 = a point) and ``yaws``
    ``[n]`` (radians). Every object also occupies the cell of its centre. Returns ``[n, S, S]``.
    """
    n = len(centres)
    lows = np.broadcast_to(np.asarray(bounds.min[:2], np.float64), (n, 2))
    highs = np.broadcast_to(np.asarray(bounds.max[:2], np.float64), (n, 2))
    return footprints_in_rooms(lows, highs, centres, sizes, yaws, grid)


def footprints_in_rooms(
    lows: NDArray[np.float64],
    highs: NDArray[np.float64],
    centres: NDArray[np.float64],
    sizes: NDArray[np.float64],
    yaws: NDArray[np.float64],
    grid: int = DEFAULT_GRID,
) -> BoolMasks:
    """``footprint_masks`` of n objects, each on the grid of its own room: ``lows`` / ``highs`` ``[n, 2]``
    are the XY bounds of each object's room (so the objects of a whole building are one call)."""
    n = len(centres)
    x0, y0 = lows[:, 0, None, None], lows[:, 1, None, None]  # [n, 1, 1]
    x1, y1 = highs[:, 0, None, None], highs[:, 1, None, None]
    step = np.arange(grid) + 0.5
    xs = x0 + step[None, None, :] * (x1 - x0) / grid  # [n, 1, S] cell centres (cell_centres)
    ys = y0 + step[None, :, None] * (y1 - y0) / grid  # [n, S, 1]
    wx = (x1 - x0) / grid
    wy = (y1 - y0) / grid
    cos, sin = np.abs(np.cos(yaws))[:, None, None], np.abs(np.sin(yaws))[:, None, None]
    hx, hy = sizes[:, 0, None, None] / 2, sizes[:, 1, None, None] / 2
    dx = xs - centres[:, 0, None, None]  # [n, 1, S] (col)
    dy = ys - centres[:, 1, None, None]  # [n, S, 1] (row)
    eps = 1e-9
    # world axes: the rectangle's half projections vs half cell widths
    overlap = (np.abs(dx) < cos * hx + sin * hy + wx / 2 - eps) & (np.abs(dy) < sin * hx + cos * hy + wy / 2 - eps)
    # the rectangle's own axes u = (c, s), v = (-s, c)
    c_raw, s_raw = np.cos(yaws)[:, None, None], np.sin(yaws)[:, None, None]
    du = dx * c_raw + dy * s_raw
    dv = -dx * s_raw + dy * c_raw
    overlap &= np.abs(du) < hx + cos * wx / 2 + sin * wy / 2 - eps
    overlap &= np.abs(dv) < hy + sin * wx / 2 + cos * wy / 2 - eps
    cols = np.clip(np.floor((centres[:, 0] - x0[:, 0, 0]) / (x1 - x0)[:, 0, 0] * grid), 0, grid - 1).astype(np.int64)
    rows = np.clip(np.floor((centres[:, 1] - y0[:, 0, 0]) / (y1 - y0)[:, 0, 0] * grid), 0, grid - 1).astype(np.int64)
    overlap[np.arange(n), rows, cols] = True
    return overlap


def object_footprints(bounds: Bounds, objects: Sequence[ObjectNode], grid: int = DEFAULT_GRID) -> BoolMasks:
    """Footprints ``[n, S, S]`` of ``objects`` in a room of ``bounds`` (an object without a size: its cell)."""
    if not objects:
        return np.zeros((0, grid, grid), bool)
    centres = np.array([o.position[:2] for o in objects], np.float64)
    sizes = np.array([o.size[:2] if o.size is not None else (0.0, 0.0) for o in objects], np.float64)
    yaws = np.array([o.yaw for o in objects], np.float64)
    return footprint_masks(bounds, centres, sizes, yaws, grid)


def room_footprints(room: Room, grid: int = DEFAULT_GRID) -> tuple[NDArray[np.int64], BoolMasks]:
    """Class indices ``[n]`` and footprints ``[n, S, S]`` of the room's objects with a known class."""
    known = [(CLASS_INDEX[c], o) for o in room.objects if (c := o.class_name) is not None]
    classes = np.array([k for k, _ in known], np.int64)
    return classes, object_footprints(room.bounds, [o for _, o in known], grid)


def scene_footprints(
    rooms: Sequence[Room], grid: int = DEFAULT_GRID
) -> tuple[NDArray[np.int64], NDArray[np.int64], BoolMasks]:
    """``room_footprints`` of every room in one call: room indices, class indices ``[n]`` and footprints
    ``[n, S, S]`` of the objects with a known class, room by room in object order."""
    known = [(r, CLASS_INDEX[c], o) for r, room in enumerate(rooms) for o in room.objects
             if (c := o.class_name) is not None]  # fmt: skip
    if not known:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, grid, grid), bool)
    room_index = np.array([r for r, _, _ in known], np.int64)
    classes = np.array([k for _, k, _ in known], np.int64)
    lows = np.array([room.bounds.min[:2] for room in rooms], np.float64)[room_index]
    highs = np.array([room.bounds.max[:2] for room in rooms], np.float64)[room_index]
    centres = np.array([o.position[:2] for _, _, o in known], np.float64)
    sizes = np.array([o.size[:2] if o.size is not None else (0.0, 0.0) for _, _, o in known], np.float64)
    yaws = np.array([o.yaw for _, _, o in known], np.float64)
    return room_index, classes, footprints_in_rooms(lows, highs, centres, sizes, yaws, grid)


def occupancy(classes: NDArray[np.int64], masks: BoolMasks, num_classes: int) -> NDArray[np.float32]:
    """Binary occupancy ``[C, S, S]`` of the given objects."""
    grid = masks.shape[-1]
    out = np.zeros((num_classes, grid, grid), np.float32)
    if len(classes):
        np.maximum.at(out, classes, masks.astype(np.float32))
    return out


def removed_count(num_objects: int, fraction: float = REMOVED_FRACTION) -> int:
    """Objects an augmented copy deletes: floor(fraction * n)."""
    return math.floor(fraction * num_objects + 1e-9)


def expected_occupancy(
    classes: NDArray[np.int64], masks: BoolMasks, num_classes: int, fraction: float = REMOVED_FRACTION
) -> NDArray[np.float32]:
    """Ground truth ``[C, S, S]``: occupancy averaged over *all* augmented copies of the room.

    Each copy deletes k = floor(fraction * n) of the n objects uniformly at random; a cell covered
    by m objects of a class is then empty with probability C(n-m, k-m) / C(n, k). This is the
    exact limit of the paper's average over many random copies (see ``sampled_occupancy``).
    """
    grid = masks.shape[-1]
    n = len(classes)
    if n == 0:
        return np.zeros((num_classes, grid, grid), np.float32)
    k = removed_count(n, fraction)
    cover = np.zeros((num_classes, grid, grid), np.int64)
    np.add.at(cover, classes, masks.astype(np.int64))
    # p_empty[m] = prod_{i<m} (k - i) / (n - i): all m covering objects are among the k deleted
    ratios = np.array([(k - i) / (n - i) if i < k else 0.0 for i in range(n)], np.float64)
    p_empty = np.concatenate([[1.0], np.cumprod(ratios)])
    return np.where(cover > 0, 1.0 - p_empty[cover], 0.0).astype(np.float32)


def sampled_occupancy(
    classes: NDArray[np.int64],
    masks: BoolMasks,
    num_classes: int,
    copies: int,
    rng: np.random.Generator,
    fraction: float = REMOVED_FRACTION,
) -> NDArray[np.float32]:
    """The paper's estimator: mean occupancy ``[C, S, S]`` over ``copies`` random augmented copies."""
    n = len(classes)
    grid = masks.shape[-1]
    if n == 0:
        return np.zeros((num_classes, grid, grid), np.float32)
    k = removed_count(n, fraction)
    keep = np.ones((copies, n), bool)
    for copy in range(copies):
        keep[copy, rng.choice(n, size=k, replace=False)] = False
    onehot = np.zeros((n, num_classes), np.float32)
    onehot[np.arange(n), classes] = 1.0
    # per copy, per class, per cell: number of kept covering objects
    flat = masks.reshape(n, -1).astype(np.float32)
    counts = np.einsum("kn,nc,ns->kcs", keep.astype(np.float32), onehot, flat)
    return (counts > 0).mean(axis=0).reshape(num_classes, grid, grid).astype(np.float32)
