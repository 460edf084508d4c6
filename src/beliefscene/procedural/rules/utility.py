"""Rules of the rooms one passes or stores things in: closet, laundry room, garage, hallway, entryway."""

from __future__ import annotations

import numpy as np

from beliefscene.procedural.groups import (
    counter_run,
    sofa_group,
)
from beliefscene.procedural.openings import (
    add_doors,
    add_windows,
    books_on_shelf,
    chance,
    clock,
    floor_plant,
    lamp_on,
    picture,
    small_on,
    uni,
    wall_decor,
)
from beliefscene.procedural.placement import (
    Canvas,
    add_wall_item,
    wall_length,
    wall_rect,
    wall_span,
)
from beliefscene.procedural.rules.pieces import (
    against_wall,
    decor,
    doors_and_windows,
    shelf_with_books,
    wall_of,
)
from beliefscene.procedural.style import Style


def closet(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    add_doors(c)
    for _ in range(int(rng.integers(1, 3))):
        shelf = against_wall(c, rng, "shelf", uni(rng, 0.6, 1.6), uni(rng, 0.3, 0.5), uni(rng, 1.6, 2.2))
        if shelf is not None and chance(rng, 0.3):
            books_on_shelf(c, rng, shelf, 1)
        if shelf is not None and chance(rng, 0.15):
            small_on(c, rng, "towel", shelf)
    if chance(rng, 0.4):
        label = "chest_of_drawers" if chance(rng, 0.5) else "cabinet"
        against_wall(c, rng, label, uni(rng, 0.6, 1.0), uni(rng, 0.4, 0.55), uni(rng, 0.8, 1.9))
    if chance(rng, style.decor["mirror"] * 0.3):
        wall_decor(c, rng, "mirror", 0.5, 1.3, 0.4)


def laundry_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style, sill=1.1)
    counters, _, _ = counter_run(c, rng, style, appliances=False, min_length=0.9)
    if not counters and chance(rng, 0.5):
        against_wall(c, rng, "sink", 0.55, 0.45, 0.86)
    if chance(rng, 0.5):
        against_wall(c, rng, "cabinet", uni(rng, 0.5, 1.0), uni(rng, 0.4, 0.6), uni(rng, 0.9, 2.0))
    if chance(rng, 0.4):
        shelf = shelf_with_books(c, rng, books=0)
        if shelf is not None and chance(rng, 0.5):
            small_on(c, rng, "towel", shelf)
    if chance(rng, style.decor["towel"] * 0.6):
        wall_decor(c, rng, "towel", 0.4, 0.5, 1.0)
    if chance(rng, 0.1):
        against_wall(c, rng, "stool", 0.35, 0.35, 0.5)


def garage(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    add_doors(c)
    outside = [w for w in c.plan.exterior]
    if outside and chance(rng, 0.8):
        wall = outside[int(rng.integers(len(outside)))]
        lo, hi = wall_span(c.plan, wall)
        w = min(uni(rng, 2.4, 4.8), hi - lo - 0.4)
        t = (lo + hi) / 2
        if w > 1.5 and not any(d.wall == wall and abs(d.t - t) < w / 2 + d.width for d in c.plan.doors):
            add_wall_item(c, "door", wall, t, w, 0.06, 0.0, 2.1)
            c.keepout.append(wall_rect(c.plan, wall, t, w, 4.5))
    add_windows(c, rng, style, per_wall=1)
    for _ in range(int(rng.integers(1, 4))):
        shelf_with_books(c, rng, books=0, depth=uni(rng, 0.4, 0.6))
    if chance(rng, 0.5):
        against_wall(c, rng, "cabinet", uni(rng, 0.8, 1.6), uni(rng, 0.45, 0.6), uni(rng, 0.9, 2.0))
    if chance(rng, 0.45):
        bench = against_wall(c, rng, "table", uni(rng, 1.2, 2.0), uni(rng, 0.6, 0.75), 0.9)
        if bench is not None and chance(rng, 0.5):
            against_wall(c, rng, "stool", 0.35, 0.35, 0.65)
    if chance(rng, 0.15):
        against_wall(c, rng, "refrigerator", 0.75, 0.7, 1.8)
    if chance(rng, 0.15):
        against_wall(c, rng, "bench", uni(rng, 1.0, 1.5), 0.4, 0.45)


def hallway(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style, per_wall=1)
    plan = c.plan
    narrow = min(plan.x1 - plan.x0, plan.y1 - plan.y0)
    long_walls = [w for w in range(4) if wall_length(plan, w) >= wall_length(plan, (w + 1) % 4)]
    for _ in range(int(rng.integers(0, 4))):
        if chance(rng, style.decor["picture"]):
            picture(c, rng, tuple(long_walls))
    depth_left = narrow - 0.9
    if depth_left >= 0.3 and chance(rng, 0.35):
        label = "cabinet" if chance(rng, 0.5) else "shelf"
        d = min(uni(rng, 0.3, 0.4), depth_left)
        item = against_wall(
            c, rng, label, uni(rng, 0.6, 1.4), d, uni(rng, 0.8, 2.0) if label == "shelf" else uni(rng, 0.75, 0.95)
        )
        if item is not None and label == "cabinet" and chance(rng, 0.4):
            (lamp_on if chance(rng, 0.4) else lambda cc, rr, b: small_on(cc, rr, "vase", b))(c, rng, item)
        elif item is not None and label == "shelf":
            books_on_shelf(c, rng, item, 1)
    if depth_left >= 0.4 and chance(rng, 0.1 if narrow < 2.2 else 0.5):
        against_wall(c, rng, "bench", uni(rng, 0.9, 1.6), 0.4, 0.45)
    if chance(rng, style.decor["plant"] * 0.4):
        floor_plant(c, rng)
    if chance(rng, style.decor["mirror"] * 0.25):
        wall_decor(c, rng, "mirror", uni(rng, 0.4, 0.8), uni(rng, 0.8, 1.4), uni(rng, 0.5, 0.9), tuple(long_walls))
    if chance(rng, style.decor["clock"] * (0.6 if narrow >= 2.2 else 0.2)):
        clock(c, rng, tuple(long_walls))


def entryway(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style)
    area = (c.plan.x1 - c.plan.x0) * (c.plan.y1 - c.plan.y0)
    if style.public and area > 12:  # a lobby: reception counter, waiting seats
        against_wall(c, rng, "counter", uni(rng, 1.6, 2.6), uni(rng, 0.6, 0.8), 1.05)
        if chance(rng, 0.6):
            sofa_group(c, rng, style, uni(rng, 1.6, 2.2))
        for _ in range(int(rng.integers(1, 4))):
            against_wall(c, rng, "chair", 0.55, 0.55, 0.85)
    if chance(rng, 0.4):
        against_wall(c, rng, "bench", uni(rng, 0.8, 1.3), uni(rng, 0.35, 0.45), 0.45)
    if chance(rng, 0.55):
        cab = against_wall(c, rng, "cabinet", uni(rng, 0.6, 1.2), uni(rng, 0.3, 0.4), uni(rng, 0.85, 1.1))
        if cab is not None:
            if chance(rng, style.decor["mirror"] + 0.2):
                wall_decor(
                    c,
                    rng,
                    "mirror",
                    cab.w * 0.8,
                    uni(rng, 0.6, 0.9),
                    cab.h + 0.2,
                    (wall_of(cab),),
                    cab.x if wall_of(cab) in (0, 2) else cab.y,
                )
            pick = rng.random()
            if pick < 0.35:
                lamp_on(c, rng, cab)
            elif pick < 0.6:
                small_on(c, rng, "vase", cab)
            elif pick < 0.75:
                small_on(c, rng, "plant", cab)
    elif chance(rng, style.decor["mirror"]):
        wall_decor(c, rng, "mirror", uni(rng, 0.5, 0.8), uni(rng, 0.8, 1.5), uni(rng, 0.4, 0.8))
    if chance(rng, 0.1):
        against_wall(c, rng, "stool", 0.35, 0.35, 0.45)
    decor(c, rng, style)
