"""Placement primitives for furnishing one room: walls, free-space tests and placed items.

Object frame: ``size = (width, depth, height)``; the front faces the object's local +y axis, i.e.
the world direction (-sin yaw, cos yaw). An object against wall 0 (south) has yaw 0, wall 1 (east)
pi/2, wall 2 (north) pi, wall 3 (west) 3 pi/2: it faces into the room. Rectangles are world XY
boxes ``(x0, y0, x1, y1)`` in metres; floor furniture is axis-aligned (yaw a multiple of pi/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from beliefscene.procedural.layout import RoomPlan

Rect = tuple[float, float, float, float]
WALL_YAW = (0.0, math.pi / 2, math.pi, 3 * math.pi / 2)
EPS = 1e-6


@dataclass(frozen=True)
class Item:
    """A placed object before it gets an id: centre (m, z = centre height), size, yaw (rad)."""

    label: str
    x: float
    y: float
    z: float
    w: float
    d: float
    h: float
    yaw: float
    floor: bool


@dataclass
class Canvas:
    """The furnishing state of one room: its plan, occupied floor, keep-out zones and wall items."""

    plan: RoomPlan
    floor: list[tuple[Rect, float]] = field(default_factory=list)
    keepout: list[Rect] = field(default_factory=list)
    wall_items: list[tuple[int, float, float, float, float, str]] = field(default_factory=list)
    items: list[Item] = field(default_factory=list)


def wall_span(plan: RoomPlan, wall: int) -> tuple[float, float]:
    """The wall's extent along its own axis (x for walls 0 and 2, y for 1 and 3)."""
    return (plan.x0, plan.x1) if wall in (0, 2) else (plan.y0, plan.y1)


def wall_length(plan: RoomPlan, wall: int) -> float:
    lo, hi = wall_span(plan, wall)
    return hi - lo


def wall_rect(plan: RoomPlan, wall: int, t: float, width: float, depth: float, offset: float = 0.0) -> Rect:
    """The floor box of an object of ``width`` along ``wall`` centred at ``t``, back ``offset`` off it."""
    a, b = t - width / 2, t + width / 2
    if wall == 0:
        return (a, plan.y0 + offset, b, plan.y0 + offset + depth)
    if wall == 2:
        return (a, plan.y1 - offset - depth, b, plan.y1 - offset)
    if wall == 3:
        return (plan.x0 + offset, a, plan.x0 + offset + depth, b)
    return (plan.x1 - offset - depth, a, plan.x1 - offset, b)


def facing_yaw(wall: int) -> float:
    """Yaw of an object standing against ``wall`` and facing into the room."""
    return WALL_YAW[wall]


def opposite(wall: int) -> int:
    return (wall + 2) % 4


def overlaps(a: Rect, b: Rect, clearance: float = 0.0) -> bool:
    return (
        a[0] < b[2] + clearance - EPS
        and b[0] < a[2] + clearance - EPS
        and a[1] < b[3] + clearance - EPS
        and b[1] < a[3] + clearance - EPS
    )


def inside(plan: RoomPlan, r: Rect, margin: float = 0.0) -> bool:
    return (
        r[0] >= plan.x0 + margin - EPS
        and r[1] >= plan.y0 + margin - EPS
        and r[2] <= plan.x1 - margin + EPS
        and r[3] <= plan.y1 - margin + EPS
    )


def is_free(canvas: Canvas, r: Rect, clearance: float = 0.1, keepout: bool = True) -> bool:
    """True when ``r`` lies in the room, ``clearance`` (m) away from floor objects and out of keep-outs."""
    if not inside(canvas.plan, r):
        return False
    if any(overlaps(r, other, clearance) for other, _ in canvas.floor):
        return False
    return not (keepout and any(overlaps(r, k) for k in canvas.keepout))


def wall_blocked(canvas: Canvas, wall: int, t0: float, t1: float, z0: float, z1: float) -> bool:
    """True when the wall interval [t0, t1] x [z0, z1] (m above the floor) meets a window, door or wall item."""
    return any(w == wall and a < t1 and t0 < b and lo < z1 and z0 < hi for w, a, b, lo, hi, _ in canvas.wall_items)


def _rect_to_item(label: str, r: Rect, z0: float, h: float, yaw: float, floor: bool) -> Item:
    dx, dy = r[2] - r[0], r[3] - r[1]
    w, d = (dx, dy) if abs(math.sin(yaw)) < 0.5 else (dy, dx)
    return Item(label, (r[0] + r[2]) / 2, (r[1] + r[3]) / 2, z0 + h / 2, w, d, h, yaw, floor)


def add_floor(canvas: Canvas, label: str, r: Rect, h: float, yaw: float) -> Item:
    """Record a floor object occupying ``r`` (height ``h`` m, standing on the floor)."""
    item = _rect_to_item(label, r, canvas.plan.z0, h, yaw, True)
    canvas.floor.append((r, h))
    canvas.items.append(item)
    return item


def add_on(
    canvas: Canvas, label: str, x: float, y: float, z_bottom: float, size: tuple[float, float, float], yaw: float
) -> Item:
    """Record an object resting on furniture (or mounted), bottom at ``z_bottom`` (absolute m)."""
    w, d, h = size
    item = Item(label, x, y, z_bottom + h / 2, w, d, h, yaw, False)
    canvas.items.append(item)
    return item


def add_on_top(
    canvas: Canvas,
    rng: np.random.Generator,
    label: str,
    base: Item,
    size: tuple[float, float, float],
    yaw: float | None = None,
) -> Item | None:
    """Put an object on top of ``base`` at a random spot of its top (None if it does not fit)."""
    w, d, _h = size
    fw, fd = (base.w, base.d) if abs(math.sin(base.yaw)) < 0.5 else (base.d, base.w)
    yaw = base.yaw if yaw is None else yaw
    ow, od = (w, d) if abs(math.sin(yaw)) < 0.5 else (d, w)
    # rotated footprints (non-right angles) are bounded by their circumscribed square
    if abs(math.sin(2 * yaw)) > 1e-6:
        ow = od = math.hypot(w, d)
    sx, sy = (fw - ow) / 2, (fd - od) / 2
    if sx < 0 or sy < 0:
        return None
    x = base.x + float(rng.uniform(-sx, sx))
    y = base.y + float(rng.uniform(-sy, sy))
    return add_on(canvas, label, x, y, base.z + base.h / 2, size, yaw)


def add_wall_item(
    canvas: Canvas, label: str, wall: int, t: float, width: float, depth: float, z0: float, h: float, block: bool = True
) -> Item:
    """A thin object on ``wall`` centred at ``t``: bottom ``z0`` m above the floor, ``depth`` m off the wall."""
    r = wall_rect(canvas.plan, wall, t, width, depth)
    item = _rect_to_item(label, r, canvas.plan.z0 + z0, h, facing_yaw(wall), False)
    canvas.items.append(item)
    if block:
        canvas.wall_items.append((wall, t - width / 2, t + width / 2, z0, z0 + h, label))
    return item


def near_wall_height(canvas: Canvas, wall: int, t0: float, t1: float, reach: float = 0.35) -> float:
    """Height (m) of the tallest floor object standing within ``reach`` of ``wall`` over [t0, t1]."""
    plan = canvas.plan
    band = wall_rect(plan, wall, (t0 + t1) / 2, t1 - t0, reach)
    return max((h for r, h in canvas.floor if overlaps(r, band)), default=0.0)


def try_wall(
    canvas: Canvas,
    rng: np.random.Generator,
    wall: int,
    width: float,
    depth: float,
    h: float,
    clearance: float = 0.1,
    tries: int = 8,
    prefer: tuple[float, ...] = (),
    offset: float = 0.0,
) -> Rect | None:
    """A free floor box against ``wall`` (trying the ``prefer`` centres first, then random ones)."""
    lo, hi = wall_span(canvas.plan, wall)
    if hi - lo < width + 2 * offset - EPS:
        return None
    lo_t, hi_t = lo + width / 2, hi - width / 2
    candidates = [min(max(t, lo_t), hi_t) for t in prefer]
    candidates += [float(t) for t in rng.uniform(lo_t, hi_t, tries)]
    for t in candidates:
        r = wall_rect(canvas.plan, wall, t, width, depth, offset)
        if is_free(canvas, r, clearance) and not wall_blocked(canvas, wall, t - width / 2, t + width / 2, 0.0, h):
            return r
    return None


def corner_centres(canvas: Canvas, wall: int, width: float) -> tuple[float, float]:
    lo, hi = wall_span(canvas.plan, wall)
    return lo + width / 2 + 0.01, hi - width / 2 - 0.01


def try_free(
    canvas: Canvas,
    rng: np.random.Generator,
    dx: float,
    dy: float,
    clearance: float = 0.3,
    tries: int = 10,
    prefer: tuple[tuple[float, float], ...] = (),
) -> Rect | None:
    """A free world-axis box of ``dx`` x ``dy`` m anywhere in the room (preferred centres first)."""
    p = canvas.plan
    lx, hx = p.x0 + dx / 2, p.x1 - dx / 2
    ly, hy = p.y0 + dy / 2, p.y1 - dy / 2
    if hx < lx or hy < ly:
        return None
    candidates = [(min(max(x, lx), hx), min(max(y, ly), hy)) for x, y in prefer]
    candidates += list(zip(rng.uniform(lx, hx, tries).tolist(), rng.uniform(ly, hy, tries).tolist(), strict=True))
    for x, y in candidates:
        r = (x - dx / 2, y - dy / 2, x + dx / 2, y + dy / 2)
        if is_free(canvas, r, clearance):
            return r
    return None


def walls_by(canvas: Canvas, rng: np.random.Generator, rule: str) -> list[int]:
    """The four walls ordered by a placement rule: ``longest``, ``far_from_door``, ``no_window``, ``window``."""
    plan = canvas.plan
    door_walls = {d.wall for d in plan.doors}
    window_walls = {w for w, *_, label in canvas.wall_items if label == "window"}
    noise = rng.uniform(0, 0.5, 4)

    def score(wall: int) -> float:
        s = wall_length(plan, wall) + float(noise[wall])
        if rule == "far_from_door":
            s -= 4.0 * (wall in door_walls) - 2.0 * (opposite(wall) in door_walls)
        elif rule == "no_window":
            s -= 4.0 * (wall in window_walls) + 1.0 * (wall in door_walls)
        elif rule == "window":
            s += 5.0 * (wall in window_walls) - 1.0 * (wall in door_walls)
        else:
            s -= 0.5 * (wall in door_walls)
        return s

    return sorted(range(4), key=lambda w: -score(w))
