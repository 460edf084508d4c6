"""Support rules: where a blind node of a class may stand in a room, and whether a placed one does.

Each class stands by one or two rules (``rules``, from ``core.classes.FACTS``; ``docs/composition.md``
section 2 says where each comes from):

- ``wall``: on the wall line of the room's outline (its floor polygon, else its box), its back on the wall,
  facing into the room, its centre at the class's mounting height (a window, a picture, a curtain);
- ``against_wall``: on free floor with its ``wall_side`` against a wall (a bed's head, a refrigerator's back);
- ``floor``: on free floor, anywhere;
- ``support``: on the top of an observed low support (a lamp on a table), its bottom on the top;
- ``unseen_support``: for a class that stands only on supports (a vase, a book, a microwave), on a surface
  the graph does not show (a side table, a sideboard, a counter a COCO detector does not name) or on a board
  of an observed tall support (a book in a shelf): a free spot, its centre at the class's usual height.

A pose (one of ``Poses``) is a box: centre (x, y, z) in metres, full size (dx, dy, dz) in the object's frame and yaw
(radians about z). A pose is *admissible* when its footprint lies inside the room, it is between floor and
ceiling, and its box overlaps no obstacle (``obstacles``: the observed objects of a known class, a door's
doorway, the blind nodes placed before it). ``judge`` checks a placed node again, rule by rule, from its
position, size and yaw alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import NDArray

from beliefscene.core.classes import CLASS_SIZE_M, DEFAULT_SIZE_M, FACTS, SUPPORT_CLASSES, Size
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.scene import BlindNode, ObjectNode, Room, SceneGraph

Rule = Literal["wall", "against_wall", "floor", "support", "unseen_support"]

TOLERANCE_M = 0.03
"""Slack of every geometric test: boxes may touch, a footprint may reach this far past the outline, a
wall object's back may be this far from the wall line."""
WALL_BAND_CELLS = 1.5
"""A cell ranks a wall pose when its centre is within this many cells (its larger side) of a wall line, plus
the depth of the object for one standing against the wall: the first two rings of cells along each wall."""
DOORWAY_M = 0.6
"""Clearance kept free on each side of an observed door, over its width: nothing stands in a doorway."""
TUCKED = frozenset({"chair", "stool"})
TUCK_M = 0.25
"""Seats that stand at a support (a table, a desk, a counter) go this far under its edge: for them a low
support's footprint is this much smaller on every side."""
NUDGES = (0.0, 0.25)
"""A free-floor pose is tried at its cell's centre and moved by these fractions of a cell along each axis
(the nearest free spot of the cell, beside the furniture)."""
SHARED_WALL_M = 0.3
"""A wall point this close (metres) to a neighbour room's outline is in a wall the two rooms share (a wall's
thickness and some slack): where a door stands, and a window does not (``ClassFacts.neighbour_wall``)."""
MAX_SUPPORT_TOP_M = 1.5
"""A support whose top is higher above the floor (a tall shelf, a wardrobe) carries no blind node."""


@dataclass(frozen=True)
class Boxes:
    """``n`` oriented boxes: centres ``[n, 3]``, half sizes ``[n, 3]``, yaws ``[n]`` (metres, radians)."""

    centres: NDArray[np.float64]
    halves: NDArray[np.float64]
    yaws: NDArray[np.float64]

    @staticmethod
    def of(items: Sequence[tuple[Sequence[float], Sequence[float], float]]) -> Boxes:
        """Boxes from (centre, full size, yaw) triples."""
        if not items:
            return Boxes(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
        return Boxes(np.array([c for c, _, _ in items], np.float64),
                     np.abs(np.array([s for _, s, _ in items], np.float64)) / 2,
                     np.array([y for _, _, y in items], np.float64))  # fmt: skip

    def __len__(self) -> int:
        return len(self.yaws)


@dataclass(frozen=True)
class Poses:
    """m candidate boxes of one full ``size`` (dx, dy, dz): the cell whose rule gives each (flat index,
    row-major) ``cells [m]``, centres ``[m, 3]`` and yaws ``[m]`` (metres, radians)."""

    cells: NDArray[np.int64]
    centres: NDArray[np.float64]
    yaws: NDArray[np.float64]
    size: Size

    def __len__(self) -> int:
        return len(self.yaws)

    def boxes(self) -> Boxes:
        """The poses as ``Boxes``."""
        halves = np.tile(np.abs(np.asarray(self.size, np.float64)) / 2, (len(self), 1))
        return Boxes(self.centres, halves, self.yaws)


def rules(label: str) -> tuple[Rule, ...]:
    """The rules a blind node of class ``label`` may stand by; a label that is no class: ``("floor",)``."""
    facts = FACTS.get(label)
    if facts is None:
        return ("floor",)
    out: list[Rule] = ["support"] if facts.tabletop_half_m is not None else []
    if facts.stands == "wall":
        out.append("wall")
    elif facts.stands == "support" and not facts.floor_too:
        out.append("unseen_support")
    elif facts.stands == "floor" or facts.floor_too:
        out.append("against_wall" if facts.wall_side is not None else "floor")
    return tuple(out)


def walls(room: Room) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The room outline's wall lines: starts ``[w, 2]`` and ends ``[w, 2]``, counter-clockwise (the room on
    their left); the floor polygon where the room has one, else its box."""
    if room.polygon and len(room.polygon) >= 3:
        points = np.asarray(room.polygon, np.float64)
        x, y = points[:, 0], points[:, 1]
        if float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) < 0:  # clockwise: turn it round
            points = points[::-1]
    else:
        (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
        points = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], np.float64)
    ends = np.roll(points, -1, axis=0)
    keep = np.hypot(*(ends - points).T) > 1e-9
    return points[keep], ends[keep]


def wall_distance(
    room: Room, points: NDArray[np.floating]
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
    """For points ``[m, 2]``: the distance to the nearest wall line ``[m]``, its index ``[m]`` and the
    position along it (metres from its start) ``[m]``."""
    starts, ends = walls(room)
    direction = ends - starts
    length = np.hypot(*direction.T)
    unit = direction / length[:, None]
    rel = np.asarray(points, np.float64)[:, None, :] - starts[None]  # [m, w, 2]
    along = np.clip((rel * unit[None]).sum(-1), 0.0, length[None])  # [m, w]
    nearest = starts[None] + along[..., None] * unit[None]
    distance = np.hypot(*(np.asarray(points, np.float64)[:, None, :] - nearest).transpose(2, 0, 1))
    best = np.argmin(distance, axis=1)
    rows = np.arange(len(best))
    return distance[rows, best], best, along[rows, best]


def neighbour_rooms(scene: SceneGraph) -> dict[str, tuple[Room, ...]]:
    """Per room id, the rooms an edge of the scene joins it to (``SceneGraph.edges``)."""
    rooms = {room.id: room for room in scene.rooms}
    out: dict[str, list[Room]] = {room.id: [] for room in scene.rooms}
    for a, b in scene.edges:
        if a in rooms and b in rooms and a != b:
            out[a].append(rooms[b])
            out[b].append(rooms[a])
    return {k: tuple(dict.fromkeys(v)) for k, v in out.items()}


def in_shared_wall(points: NDArray[np.floating], neighbours: Sequence[Room]) -> NDArray[np.bool_]:
    """``[m]`` whether points ``[m, 2]`` lie within ``SHARED_WALL_M`` of a neighbour room's outline."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    out = np.zeros(len(points), bool)
    for room in neighbours:
        if len(points):
            out |= wall_distance(room, points)[0] <= SHARED_WALL_M
    return out


def shares_a_wall(room: Room, neighbours: Sequence[Room], step: float = 0.1) -> bool:
    """Whether any point of the room's wall lines (every ``step`` metres) is in a wall shared with one of
    ``neighbours``."""
    if not neighbours:
        return False
    starts, ends = walls(room)
    points = [start + (end - start) * t for start, end in zip(starts, ends, strict=True)
              for t in np.linspace(0.0, 1.0, max(2, int(np.hypot(*(end - start)) / step) + 1))]  # fmt: skip
    return bool(in_shared_wall(np.array(points), neighbours).any())


def neighbour_wall_ok(
    label: str, points: NDArray[np.floating], room: Room, neighbours: Sequence[Room]
) -> NDArray[np.bool_]:
    """``[m]`` whether wall poses of ``label`` centred at points ``[m, 2]`` keep its ``neighbour_wall`` fact:
    a door in a wall shared with a neighbour (any wall where the room shares none), a window in a wall
    shared with none; all points for the other classes."""
    facts = FACTS.get(label)
    points = np.asarray(points, np.float64).reshape(-1, 2)
    if facts is None or facts.neighbour_wall is None:
        return np.ones(len(points), bool)
    shared = in_shared_wall(points, neighbours)
    if facts.neighbour_wall:
        return shared if shares_a_wall(room, neighbours) else np.ones(len(points), bool)
    return ~shared


def inside_room(room: Room, points: NDArray[np.floating], tolerance: float = TOLERANCE_M) -> NDArray[np.bool_]:
    """``[m]`` whether points ``[m, 2]`` lie inside the room's outline or within ``tolerance`` of it."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    if room.polygon and len(room.polygon) >= 3:
        inside = PolygonPath(np.asarray(room.polygon, np.float64)).contains_points(points)
        return inside | (wall_distance(room, points)[0] <= tolerance)
    (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
    x, y = points[:, 0], points[:, 1]
    inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    # only a point within ``tolerance`` of the box on both axes can be that close to one of its walls
    band = ~inside & (x >= x0 - tolerance) & (x <= x1 + tolerance) & (y >= y0 - tolerance) & (y <= y1 + tolerance)
    if band.any():
        inside[band] = wall_distance(room, points[band])[0] <= tolerance
    return inside


def outline_points(
    centres: NDArray[np.floating], halves: NDArray[np.floating], yaws: NDArray[np.floating]
) -> NDArray[np.float64]:
    """``[m, 9, 2]``: corners, edge midpoints and centre of m footprints (centres ``[m, 2]``, half sizes
    ``[m, 2]``, yaws ``[m]``)."""
    signs = np.array([[u, v] for u in (-1, 0, 1) for v in (-1, 0, 1)], np.float64)  # [9, 2]
    local = signs[None] * np.asarray(halves, np.float64)[:, None, :2]  # [m, 9, 2]
    cos, sin = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    x = cos * local[..., 0] - sin * local[..., 1]
    y = sin * local[..., 0] + cos * local[..., 1]
    return np.stack([x, y], -1) + np.asarray(centres, np.float64)[:, None, :2]


def overlaps(poses: Boxes, others: Boxes, tolerance: float = TOLERANCE_M) -> NDArray[np.bool_]:
    """``[m, n]`` whether each pose's box overlaps each other box by more than ``tolerance`` (metres) on
    every axis: z intervals, then the footprints by the separating-axis test of two rectangles."""
    m, n = len(poses), len(others)
    out = np.zeros((m, n), bool)
    if m == 0 or n == 0:
        return out
    dz = np.abs(poses.centres[:, None, 2] - others.centres[None, :, 2])
    near = dz < poses.halves[:, None, 2] + others.halves[None, :, 2] - tolerance
    # two rectangles that intersect have centres at most the sum of their circumradii apart: only such
    # pairs need the separating-axis test
    radius_a, radius_b = np.hypot(*poses.halves[:, :2].T), np.hypot(*others.halves[:, :2].T)
    apart = np.hypot(*(others.centres[None, :, :2] - poses.centres[:, None, :2]).transpose(2, 0, 1))
    i, j = np.nonzero(near & (apart <= radius_a[:, None] + radius_b[None, :] + 1e-9))
    if len(i) == 0:
        return out
    delta = others.centres[j, :2] - poses.centres[i, :2]  # [p, 2]
    a_axes = [np.stack([np.cos(poses.yaws[i]), np.sin(poses.yaws[i])], -1),
              np.stack([-np.sin(poses.yaws[i]), np.cos(poses.yaws[i])], -1)]  # fmt: skip
    b_axes = [np.stack([np.cos(others.yaws[j]), np.sin(others.yaws[j])], -1),
              np.stack([-np.sin(others.yaws[j]), np.cos(others.yaws[j])], -1)]  # fmt: skip
    hit = np.ones(len(i), bool)
    for axis in a_axes + b_axes:
        reach = sum(poses.halves[i, k] * np.abs((axis * a_axes[k]).sum(-1)) for k in range(2))
        reach = reach + sum(others.halves[j, k] * np.abs((axis * b_axes[k]).sum(-1)) for k in range(2))
        hit &= np.abs((delta * axis).sum(-1)) < reach - tolerance
    out[i, j] = hit
    return out


def _oriented(size: Sequence[float], like: Size) -> Size:
    """``size`` with its two horizontal sides in the order of the class's typical ``like`` (long side first
    when the class's is)."""
    a, b = sorted((abs(float(size[0])), abs(float(size[1]))), reverse=like[0] >= like[1])
    return (a, b, abs(float(size[2])))


def node_size(room: Room, label: str) -> Size:
    """A blind node's full size (dx, dy, dz): the median of the room's observed objects of its class with a
    size, else the class's typical size; its height at most the room's."""
    like = CLASS_SIZE_M.get(label, DEFAULT_SIZE_M)
    seen = [_oriented(o.size, like) for o in room.objects if o.size is not None and o.class_name == label]
    size = tuple(float(v) for v in np.median(np.array(seen), axis=0)) if seen else like
    height = room.bounds.max[2] - room.bounds.min[2]
    return (size[0], size[1], min(size[2], height) if height > 0 else size[2])


def _is_support(obj: ObjectNode, floor: float) -> bool:
    """A low support (``SUPPORT_CLASSES``, top at most ``MAX_SUPPORT_TOP_M`` above ``floor``) of known size."""
    return (obj.class_name in SUPPORT_CLASSES and obj.size is not None
            and obj.position[2] + abs(obj.size[2]) / 2 - floor <= MAX_SUPPORT_TOP_M)  # fmt: skip


def supports(room: Room) -> list[ObjectNode]:
    """The room's observed low supports (``_is_support``)."""
    return [o for o in room.objects if _is_support(o, room.bounds.min[2])]


BUILT_INTO = {"sink": "counter", "stove": "counter", "oven": "counter"}
"""Classes built into another's run: a kitchen's sink, hob and oven stand in its counter (ProcTHOR places
sinks and stove burners in countertops; the generator's kitchens do the same): they may overlap it."""
RESTING_M = 0.2
"""An observed small thing (a class that may stand on a support, a cushion) whose bottom is this high above
the floor rests on something, perhaps on the unseen object itself: it blocks no floor pose."""


def _apart(a: str, b: str) -> bool:
    """Whether objects of classes ``a`` and ``b`` may overlap whatever their boxes (either way round): a
    window and a curtain; a window (in the wall) or a curtain (cloth) and anything not on a wall. A door is
    apart from nothing: its doorway stays clear. A class ``BUILT_INTO`` another may stand in it."""
    if {a, b} == {"window", "curtain"} or BUILT_INTO.get(a) == b or BUILT_INTO.get(b) == a:
        return True
    for one, two in ((a, b), (b, a)):
        other = FACTS.get(two)
        if one in ("window", "curtain") and (other is None or other.stands != "wall"):
            return True
    return False


def _ignores(label: str, obstacle: ObjectNode, floor: float) -> bool:
    """Whether an observed object is no obstacle to a blind node of ``label``: the two are ``_apart``; a
    class that stands only on supports may stand in a tall support (a book on a shelf's board); a small thing
    resting above the floor (``RESTING_M``) may rest on a floor object (the cushion on the hidden sofa)."""
    c = obstacle.class_name or ""
    if _apart(label, c):
        return True
    if obstacle.size is None or obstacle.position is None:
        return True
    other = FACTS.get(c)
    if c in SUPPORT_CLASSES and not _is_support(obstacle, floor):
        return "unseen_support" in rules(label)
    resting = obstacle.position[2] - abs(obstacle.size[2]) / 2 >= floor + RESTING_M
    small = other is not None and (other.tabletop_half_m is not None or c == "cushion")
    return small and resting and bool({"floor", "against_wall"} & set(rules(label)))


def tall_supports(room: Room) -> list[ObjectNode]:
    """The room's observed supports too tall to stand on (a shelf, a wardrobe): what stands in them stands on
    a board inside."""
    floor = room.bounds.min[2]
    return [o for o in room.objects
            if o.class_name in SUPPORT_CLASSES and o.size is not None and not _is_support(o, floor)]  # fmt: skip


def _footprint_contains(obj: ObjectNode, px: NDArray[np.float64], py: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``[m]`` whether the points (``px``, ``py`` ``[m]``) lie in ``obj``'s oriented footprint."""
    assert obj.size is not None
    cos, sin = math.cos(obj.yaw), math.sin(obj.yaw)
    dx, dy = px - obj.position[0], py - obj.position[1]
    return (np.abs(cos * dx + sin * dy) <= abs(obj.size[0]) / 2) & (
        np.abs(-sin * dx + cos * dy) <= abs(obj.size[1]) / 2
    )


def obstacles(room: Room, label: str) -> Boxes:
    """What a blind node of ``label`` may not overlap: every observed object of a known class with a size
    (its box; but those ``_ignores`` names), a door's doorway (``DOORWAY_M`` on each side, floor to its top)."""
    floor = room.bounds.min[2]
    items: list[tuple[Sequence[float], Sequence[float], float]] = []
    for o in room.objects:
        c = o.class_name
        if c is None or o.size is None:
            continue
        if _ignores(label, o, floor):
            continue
        size = [abs(v) for v in o.size]
        if c == "door":
            top = o.position[2] + size[2] / 2
            wide = 0 if size[0] >= size[1] else 1
            size[1 - wide] += 2 * DOORWAY_M
            items.append(((o.position[0], o.position[1], (floor + top) / 2), (size[0], size[1], top - floor), o.yaw))
        elif label in TUCKED and _is_support(o, floor):  # a chair goes under the table's edge
            items.append((o.position, [max(size[0] - 2 * TUCK_M, 0.0), max(size[1] - 2 * TUCK_M, 0.0), size[2]], o.yaw))
        else:
            items.append((o.position, size, o.yaw))
    return Boxes.of(items)


def _z_range(room: Room, z: NDArray[np.float64], half: float) -> NDArray[np.float64]:
    """Centre heights ``z`` clamped so a box of half height ``half`` stays between floor and ceiling."""
    floor, ceiling = room.bounds.min[2], room.bounds.max[2]
    return np.clip(z, floor + half, max(floor + half, ceiling - half))


def cell_poses(room: Room, label: str, grid: int, size: Size | None = None) -> Poses:
    """The poses the rules of ``label`` give a blind node of full ``size`` (None: ``node_size``) in each cell
    of an S x S grid, before any obstacle is considered, cell by cell (``Poses.cells`` ascending):

    - a cell whose centre is on a low support's top (a class with the ``support`` rule): that support's top,
      centred on the cell;
    - ``wall``: the nearest wall line's point to the cell centre (cells within
      ``WALL_BAND_CELLS``), slid along the wall so the object fits on it, its back on the wall, its centre at
      the class's mounting height;
    - ``against_wall``: the same wall point with the object's ``wall_side`` on it, on the floor (cells within
      the band plus the object's depth);
    - ``floor`` (and ``unseen_support``, at the class's usual height): the cell centre, then moved by
      ``NUDGES`` of a cell, its sides along the room's axes, then turned a quarter.
    """
    size = size or node_size(room, label)
    facts = FACTS.get(label)
    allowed = rules(label)
    xs, ys = cell_centres(room.bounds, grid)
    px, py = (a.ravel() for a in np.meshgrid(xs, ys))
    cell = max((room.bounds.max[0] - room.bounds.min[0]) / grid, (room.bounds.max[1] - room.bounds.min[1]) / grid)
    floor = room.bounds.min[2]
    parts: list[tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]] = []  # cells, centres, yaws

    def add(cells: NDArray[np.int64], x: NDArray[np.floating], y: NDArray[np.floating], z: float,
            yaw: float | NDArray[np.float64]) -> None:  # fmt: skip
        centres = np.stack([x, y, np.full(len(cells), z)], 1).astype(np.float64)
        parts.append((cells, centres, np.broadcast_to(np.asarray(yaw, np.float64), len(cells)).copy()))

    if "support" in allowed:
        for s in supports(room):
            assert s.size is not None
            k = np.flatnonzero(_footprint_contains(s, px, py))
            add(k, px[k], py[k], s.position[2] + abs(s.size[2]) / 2 + size[2] / 2, s.yaw)
    if "unseen_support" in allowed:  # in a tall support (a shelf's board), at the class's usual height
        for s in tall_supports(room):
            assert s.size is not None
            bottom, top = s.position[2] - abs(s.size[2]) / 2, s.position[2] + abs(s.size[2]) / 2
            z = min(max(floor + (facts.height_m if facts else size[2] / 2), bottom + size[2] / 2), top - size[2] / 2)
            k = np.flatnonzero(_footprint_contains(s, px, py))
            add(k, px[k], py[k], z, s.yaw)
    wall_rule = next((r for r in allowed if r in ("wall", "against_wall")), None)
    if wall_rule is not None:
        starts, ends = walls(room)
        head = facts is not None and facts.wall_side == "head"
        width, depth = (size[1], size[0]) if head else (size[0], size[1])
        distance, index, along = wall_distance(room, np.stack([px, py], 1))
        band = WALL_BAND_CELLS * cell + (depth if wall_rule == "against_wall" else 0.0)
        height = facts.height_m if facts is not None and wall_rule != "against_wall" else size[2] / 2
        z = float(_z_range(room, np.array([floor + height]), size[2] / 2)[0])
        k = np.flatnonzero(distance <= band)
        start, end = starts[index[k]], ends[index[k]]  # [n, 2]
        length = np.hypot(*(end - start).T)
        unit = (end - start) / length[:, None]
        t = np.where(
            length >= width, np.clip(along[k], width / 2, np.maximum(length - width / 2, width / 2)), length / 2
        )
        normal = np.stack([-unit[:, 1], unit[:, 0]], 1)  # into the room (counter-clockwise walls)
        centre = start + t[:, None] * unit + normal * (depth / 2 + TOLERANCE_M / 2)
        yaw = np.arctan2(normal[:, 1], normal[:, 0]) if head else np.arctan2(unit[:, 1], unit[:, 0])
        add(k, centre[:, 0], centre[:, 1], z, yaw)
    free = next((r for r in allowed if r in ("floor", "unseen_support")), None)
    if free is not None:
        height = facts.height_m if free == "unseen_support" and facts is not None else size[2] / 2
        z = float(_z_range(room, np.array([floor + height]), size[2] / 2)[0])
        steps = [(0.0, 0.0)] + [(sx * f, sy * f) for f in NUDGES[1:] for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        cx = (room.bounds.max[0] - room.bounds.min[0]) / grid
        cy = (room.bounds.max[1] - room.bounds.min[1]) / grid
        # per cell: every step, each at both yaws
        u = np.repeat([u for u, _ in steps], 2)
        v = np.repeat([v for _, v in steps], 2)
        turns = np.tile([0.0, math.pi / 2], len(steps))
        k = np.repeat(np.arange(grid * grid), len(u))
        add(k, px[k] + np.tile(u, grid * grid) * cx, py[k] + np.tile(v, grid * grid) * cy, z,
            np.tile(turns, grid * grid))  # fmt: skip
    if not parts:
        return Poses(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), size)
    cells = np.concatenate([p[0] for p in parts]).astype(np.int64)
    order = np.argsort(cells, kind="stable")  # cell by cell, each cell's poses in the rules' order
    centres = np.concatenate([p[1] for p in parts])
    return Poses(cells[order], centres[order], np.concatenate([p[2] for p in parts])[order], size)


def admissible(room: Room, poses: Poses, blocked: Boxes) -> NDArray[np.bool_]:
    """``[m]`` whether each pose's footprint is inside the room, its box between floor and ceiling and free
    of every ``blocked`` box (``obstacles`` and the blind nodes placed before)."""
    if not len(poses):
        return np.zeros(0, bool)
    boxes = poses.boxes()
    points = outline_points(boxes.centres[:, :2], boxes.halves[:, :2], boxes.yaws)
    inside = inside_room(room, points.reshape(-1, 2)).reshape(len(poses), -1).all(1)
    floor, ceiling = room.bounds.min[2], room.bounds.max[2]
    low = boxes.centres[:, 2] - boxes.halves[:, 2] >= floor - TOLERANCE_M
    high = boxes.centres[:, 2] + boxes.halves[:, 2] <= max(ceiling, floor) + TOLERANCE_M
    return inside & low & high & ~overlaps(boxes, blocked).any(1)


def blind_obstacles(label: str, placed: Sequence[BlindNode]) -> list[Boxes]:
    """The boxes of the room's ``placed`` blind nodes that a blind node of ``label`` may not overlap: all but
    those of a class ``_apart`` from it (the same either way round)."""
    return [node_box(b) for b in placed if b.position is not None and not _apart(label, b.label)]


def node_box(node: BlindNode) -> Boxes:
    """The box of a placed blind node (its size, else its class's typical size)."""
    size = node.size or CLASS_SIZE_M.get(node.label, DEFAULT_SIZE_M)
    return Boxes.of([(node.position or (0.0, 0.0, 0.0), size, node.yaw)])


def judge(room: Room, node: BlindNode, others: Sequence[BlindNode] = ()) -> tuple[Rule, dict[str, bool]]:
    """The rule a placed blind node is judged by and, per check, whether it holds: ``inside_room`` (its
    footprint), ``floor_to_ceiling`` (its box), ``free`` (overlapping no observed object of a known class,
    no doorway and none of ``others``, the room's other placed blind nodes), and the rule's own:
    ``on_support`` (its centre over a low support, its bottom on that top), ``on_wall`` (its back on a wall
    line, within ``TOLERANCE_M``), ``against_wall`` (one side on a wall line), ``rule_allowed`` (the class
    may stand so). The rule: ``support`` when it is on a support, else its class's wall or floor rule."""
    box = node_box(node)
    centre, half = box.centres[0], box.halves[0]
    floor, ceiling = room.bounds.min[2], room.bounds.max[2]
    points = outline_points(centre[None, :2], half[None, :2], box.yaws)[0]
    checks = {
        "inside_room": bool(inside_room(room, points).all()),
        "floor_to_ceiling": bool(centre[2] - half[2] >= floor - TOLERANCE_M
                                 and centre[2] + half[2] <= max(ceiling, floor) + TOLERANCE_M),
    }  # fmt: skip
    blocked = obstacles(room, node.label)
    rest = blind_obstacles(node.label, [o for o in others if o is not node])
    checks["free"] = not overlaps(box, blocked).any() and not any(overlaps(box, o).any() for o in rest)
    on_support = any(
        _contains(s, centre[:2]) and abs(s.position[2] + abs(s.size[2]) / 2 - (centre[2] - half[2])) <= TOLERANCE_M
        for s in supports(room) if s.size is not None
    ) or ("unseen_support" in rules(node.label) and any(
        _contains(s, centre[:2]) and s.position[2] - abs(s.size[2]) / 2 - TOLERANCE_M <= centre[2] - half[2]
        and centre[2] + half[2] <= s.position[2] + abs(s.size[2]) / 2 + TOLERANCE_M
        for s in tall_supports(room) if s.size is not None
    ))  # fmt: skip
    allowed = rules(node.label)
    if on_support and {"support", "unseen_support"} & set(allowed):
        rule: Rule = "support"
    else:
        rule = next((r for r in allowed if r != "support"), "support")
    checks["rule_allowed"] = rule in allowed and (rule != "support" or on_support)
    if rule in ("wall", "against_wall"):
        # the side on the wall: the footprint's edge midpoints; one of them on a wall line
        sides = points[[1, 3, 5, 7]]
        checks["against_wall" if rule == "against_wall" else "on_wall"] = bool(
            (wall_distance(room, sides)[0] <= TOLERANCE_M).any()
        )
    if rule == "support":
        checks["on_support"] = on_support
    if rule == "unseen_support":  # at the usual height of the class on a support (clamped to the room)
        facts = FACTS[node.label]
        usual = float(_z_range(room, np.array([floor + facts.height_m]), half[2])[0])
        checks["at_support_height"] = abs(centre[2] - usual) <= TOLERANCE_M
    return rule, checks


def _contains(obj: ObjectNode, point: NDArray[np.floating]) -> bool:
    """Whether ``point`` (x, y) lies in ``obj``'s oriented footprint (within ``TOLERANCE_M``)."""
    assert obj.size is not None
    cos, sin = math.cos(obj.yaw), math.sin(obj.yaw)
    dx, dy = point[0] - obj.position[0], point[1] - obj.position[1]
    return (abs(cos * dx + sin * dy) <= abs(obj.size[0]) / 2 + TOLERANCE_M
            and abs(-sin * dx + cos * dy) <= abs(obj.size[1]) / 2 + TOLERANCE_M)  # fmt: skip
