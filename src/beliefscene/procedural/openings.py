"""Openings and decor shared by all room rules: doors, windows, curtains, wall art, plants, lamps.

Heights passed to wall items are metres above the room's floor.
"""

from __future__ import annotations

import numpy as np

from beliefscene.procedural.placement import (
    Canvas,
    Item,
    add_floor,
    add_on,
    add_on_top,
    add_wall_item,
    is_free,
    near_wall_height,
    wall_blocked,
    wall_rect,
    wall_span,
)
from beliefscene.procedural.style import Style


def chance(rng: np.random.Generator, p: float) -> bool:
    return bool(rng.random() < p)


def uni(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def add_doors(canvas: Canvas) -> None:
    """Door objects (thin, on the wall) and a swing keep-out in front of every opening."""
    plan = canvas.plan
    for door in plan.doors:
        reach = (plan.y1 - plan.y0) if door.wall in (0, 2) else (plan.x1 - plan.x0)
        canvas.keepout.append(wall_rect(plan, door.wall, door.t, door.width + 0.1, min(0.9, 0.6 * reach)))
        t0, t1 = door.t - door.width / 2, door.t + door.width / 2
        if door.leaf:
            height = 2.1 if door.width > 1.5 else 2.05
            add_wall_item(canvas, "door", door.wall, door.t, door.width, 0.05, 0.0, height)
        else:
            canvas.wall_items.append((door.wall, t0, t1, 0.0, 2.1, "opening"))


def add_windows(
    canvas: Canvas,
    rng: np.random.Generator,
    style: Style,
    walls: tuple[int, ...] | None = None,
    sill: float | None = None,
    width: float | None = None,
    height: float | None = None,
    per_wall: int = 4,
) -> list[Item]:
    """Windows spread over the room's exterior walls (or ``walls``), avoiding doors."""
    plan = canvas.plan
    placed: list[Item] = []
    sill = style.window_sill if sill is None else sill
    wh = min(style.window_height if height is None else height, plan.height - sill - 0.2)
    for wall in plan.exterior if walls is None else walls:
        lo, hi = wall_span(plan, wall)
        length = hi - lo
        count = min(per_wall, max(1, int(length / style.window_spacing)))
        if length < 1.0:
            continue
        ww = min((style.window_width if width is None else width) * uni(rng, 0.9, 1.1), length / count - 0.3)
        if ww < 0.4:
            continue
        for k in range(count):
            t = lo + (k + 0.5) * length / count + uni(rng, -0.15, 0.15) * (length / count - ww)
            if wall_blocked(canvas, wall, t - ww / 2 - 0.1, t + ww / 2 + 0.1, 0.0, plan.height):
                continue
            placed.append(add_wall_item(canvas, "window", wall, t, ww, 0.08, sill, wh))
    return placed


def windows_of(canvas: Canvas) -> list[tuple[int, float, float, float, float]]:
    """(wall, t0, t1, sill, top) of the room's windows."""
    return [(w, a, b, lo, hi) for w, a, b, lo, hi, label in canvas.wall_items if label == "window"]


def add_curtains(canvas: Canvas, rng: np.random.Generator) -> None:
    """A pair of curtain panels at each window: floor-length where nothing stands there, else sill-length."""
    for wall, t0, t1, sill, top in windows_of(canvas):
        panel = uni(rng, 0.3, 0.5)
        for t in (t0 + panel / 2 - 0.1, t1 - panel / 2 + 0.1):
            low = 0.03 if near_wall_height(canvas, wall, t - panel / 2, t + panel / 2, 0.3) == 0.0 else sill - 0.1
            z_top = min(top + 0.15, canvas.plan.height - 0.05)
            add_wall_item(canvas, "curtain", wall, t, panel, 0.1, low, z_top - low, block=False)


def wall_decor(
    canvas: Canvas,
    rng: np.random.Generator,
    label: str,
    width: float,
    height: float,
    z0: float,
    walls: tuple[int, ...] = (0, 1, 2, 3),
    prefer_t: float | None = None,
    tries: int = 6,
) -> Item | None:
    """A thin wall object (picture, mirror, clock, towel, tv) on a free stretch of wall above furniture."""
    plan = canvas.plan
    if z0 + height > plan.height - 0.05:
        height = plan.height - 0.05 - z0
        if height <= 0.05:
            return None
    for _ in range(tries):
        wall = int(walls[int(rng.integers(len(walls)))])
        lo, hi = wall_span(plan, wall)
        if hi - lo < width + 0.2:
            continue
        t = prefer_t if prefer_t is not None else uni(rng, lo + width / 2 + 0.1, hi - width / 2 - 0.1)
        t = min(max(t, lo + width / 2 + 0.05), hi - width / 2 - 0.05)
        prefer_t = None
        if wall_blocked(canvas, wall, t - width / 2 - 0.05, t + width / 2 + 0.05, z0 - 0.05, z0 + height + 0.05):
            continue
        if near_wall_height(canvas, wall, t - width / 2, t + width / 2) > z0 - 0.05:
            continue
        return add_wall_item(canvas, label, wall, t, width, 0.04 if label != "tv" else 0.08, z0, height)
    return None


def picture(
    canvas: Canvas, rng: np.random.Generator, walls: tuple[int, ...] = (0, 1, 2, 3), t: float | None = None
) -> None:
    w = uni(rng, 0.4, 1.2)
    h = w * uni(rng, 0.6, 1.1)
    wall_decor(canvas, rng, "picture", w, h, uni(rng, 1.35, 1.65) - h / 2 + 0.3, walls, t)


def clock(canvas: Canvas, rng: np.random.Generator, walls: tuple[int, ...] = (0, 1, 2, 3)) -> None:
    s = uni(rng, 0.25, 0.4)
    wall_decor(canvas, rng, "clock", s, s, uni(rng, 1.8, 2.1), walls)


def floor_plant(canvas: Canvas, rng: np.random.Generator) -> Item | None:
    """A potted plant on the floor beside a window (or in a corner), or a small one on a window sill."""
    plan = canvas.plan
    windows = windows_of(canvas)
    size = uni(rng, 0.3, 0.55)
    h = uni(rng, 0.5, 1.5)
    options: list[tuple[int, float]] = []
    for wall, t0, t1, sill, _ in windows:
        options += [(wall, t0 - size / 2 - 0.05), (wall, t1 + size / 2 + 0.05)]
        if h < sill:
            options.append((wall, (t0 + t1) / 2))
    order = rng.permutation(len(options)).tolist() if options else []
    for k in order:
        wall, t = options[k]
        r = wall_rect(plan, wall, t, size, size, 0.05)
        if is_free(canvas, r, 0.05) and not wall_blocked(canvas, wall, t - size / 2, t + size / 2, 0.0, min(h, 0.8)):
            return add_floor(canvas, "plant", r, h, 0.0)
    if windows and chance(rng, 0.7):
        wall, t0, t1, sill, _ = windows[int(rng.integers(len(windows)))]
        s = uni(rng, 0.15, 0.25)
        t = uni(rng, t0 + s / 2, t1 - s / 2) if t1 - t0 > s else (t0 + t1) / 2
        r = wall_rect(plan, wall, t, s, s, 0.02)
        return add_on(
            canvas, "plant", (r[0] + r[2]) / 2, (r[1] + r[3]) / 2, plan.z0 + sill, (s, s, uni(rng, 0.2, 0.4)), 0.0
        )
    for wall in rng.permutation(4).tolist():
        lo, hi = wall_span(plan, wall)
        for t in (lo + size / 2 + 0.02, hi - size / 2 - 0.02):
            r = wall_rect(plan, wall, t, size, size, 0.02)
            if is_free(canvas, r, 0.05):
                return add_floor(canvas, "plant", r, h, 0.0)
    return None


def lamp_on(canvas: Canvas, rng: np.random.Generator, base: Item) -> Item | None:
    s = uni(rng, 0.2, 0.35)
    return add_on_top(canvas, rng, "lamp", base, (s, s, uni(rng, 0.35, 0.6)), 0.0)


def small_on(canvas: Canvas, rng: np.random.Generator, label: str, base: Item) -> Item | None:
    """A vase, book, clock or plant resting on ``base``."""
    sizes = {
        "vase": (uni(rng, 0.1, 0.2), uni(rng, 0.1, 0.2), uni(rng, 0.2, 0.4)),
        "book": (uni(rng, 0.15, 0.3), uni(rng, 0.2, 0.3), uni(rng, 0.03, 0.2)),
        "clock": (uni(rng, 0.15, 0.25), 0.08, uni(rng, 0.15, 0.25)),
        "plant": (uni(rng, 0.15, 0.3), uni(rng, 0.15, 0.3), uni(rng, 0.2, 0.45)),
        "tv": (uni(rng, 0.5, 0.7), 0.2, uni(rng, 0.35, 0.5)),
        "microwave": (uni(rng, 0.45, 0.55), uni(rng, 0.35, 0.42), uni(rng, 0.27, 0.32)),
        "towel": (uni(rng, 0.2, 0.35), uni(rng, 0.2, 0.3), uni(rng, 0.05, 0.12)),
    }
    return add_on_top(canvas, rng, label, base, sizes[label])


def books_on_shelf(canvas: Canvas, rng: np.random.Generator, shelf: Item, count: int) -> None:
    """Rows of books standing on the levels of a shelf (inside its footprint)."""
    levels = max(1, int((shelf.h - 0.2) / 0.38))
    for _ in range(count):
        w = min(uni(rng, 0.2, 0.6), shelf.w * 0.9)
        d = min(uni(rng, 0.15, 0.25), shelf.d * 0.9)
        z_bottom = shelf.z - shelf.h / 2 + 0.05 + 0.38 * int(rng.integers(levels))
        item = Item("book", shelf.x, shelf.y, 0.0, shelf.w, shelf.d, 0.0, shelf.yaw, False)
        placed = add_on_top(canvas, rng, "book", item, (w, d, uni(rng, 0.18, 0.3)))
        if placed is not None:  # move it from the top of the stand-in base down to its level
            canvas.items[-1] = Item(
                "book", placed.x, placed.y, z_bottom + placed.h / 2, w, d, placed.h, shelf.yaw, False
            )
