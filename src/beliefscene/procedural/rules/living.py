"""Rules of the living spaces: bedroom, kitchen, living room and dining room."""

from __future__ import annotations

import math

import numpy as np

from beliefscene.procedural.groups import (
    bed_group,
    counter_run,
    desk_with_chair,
    sofa_group,
    table_group,
)
from beliefscene.procedural.openings import (
    add_curtains,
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
    Item,
    add_floor,
    facing_yaw,
    is_free,
    try_free,
    try_wall,
    wall_rect,
    wall_span,
    walls_by,
)
from beliefscene.procedural.rules.pieces import (
    against_wall,
    decor,
    doors_and_windows,
    restore,
    shelf_with_books,
    snapshot,
    wall_of,
)
from beliefscene.procedural.style import Style


def bedroom(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style)
    area = (c.plan.x1 - c.plan.x0) * (c.plan.y1 - c.plan.y0)
    double = (area >= 10.0 and chance(rng, 0.85)) or chance(rng, 0.3)
    width = style.bed_width if double else float(rng.choice([0.9, 1.0, 1.2]))
    snap = snapshot(c)
    bed = bed_group(c, rng, style, width)
    if bed is None:  # the door keep-outs left no wall: drop them (never a bedroom without a bed)
        restore(c, snap)
        keep, c.keepout = c.keepout, []
        bed = bed_group(c, rng, style, 0.9)
        c.keepout = keep
    if bed is not None:
        picture(c, rng, (wall_of(bed),), bed.x if wall_of(bed) in (0, 2) else bed.y)
        if chance(rng, 0.15):
            r = wall_rect(
                c.plan, wall_of(bed), bed.x if wall_of(bed) in (0, 2) else bed.y, bed.w * 0.8, 0.4, bed.d + 0.05
            )
            if is_free(c, r, 0.05):
                add_floor(c, "bench", r, 0.45, bed.yaw)
    if chance(rng, style.wardrobe):
        against_wall(
            c, rng, "cabinet", uni(rng, 1.0, 2.0) * style.scale, uni(rng, 0.55, 0.62), uni(rng, 1.9, 2.2), "no_window"
        )
    if chance(rng, 0.6):
        chest = against_wall(c, rng, "chest_of_drawers", uni(rng, 0.8, 1.2), uni(rng, 0.42, 0.5), uni(rng, 0.75, 1.0))
        if chest is not None:
            top = chest.z + chest.h / 2 - c.plan.z0
            if chance(rng, style.decor["mirror"]):
                wall_decor(
                    c,
                    rng,
                    "mirror",
                    chest.w * 0.8,
                    uni(rng, 0.6, 0.9),
                    top + 0.15,
                    (wall_of(chest),),
                    chest.x if wall_of(chest) in (0, 2) else chest.y,
                )
            if chance(rng, 0.2):
                small_on(c, rng, "tv", chest)
            elif chance(rng, style.decor["vase"] * 0.5):
                small_on(c, rng, "vase", chest)
            elif chance(rng, 0.2):
                lamp_on(c, rng, chest)
    if chance(rng, 0.25):
        desk = desk_with_chair(c, rng, style, walls_by(c, rng, style.desk_wall_rule), 1.0)
        if desk is not None and chance(rng, 0.5):
            lamp_on(c, rng, desk)
    if chance(rng, 0.25):
        shelf_with_books(c, rng)
    if chance(rng, 0.2):
        s = uni(rng, 0.6, 0.8)
        against_wall(c, rng, "chair", s, s, 0.9)
    if chance(rng, style.decor["mirror"] * 0.4):
        wall_decor(c, rng, "mirror", uni(rng, 0.4, 0.6), uni(rng, 1.2, 1.6), uni(rng, 0.3, 0.5))
    if chance(rng, style.decor["curtain"] + 0.1):
        add_curtains(c, rng)
    decor(c, rng, style)


def kitchen(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style, sill=uni(rng, 1.0, 1.15))
    counters, stove, fridge = counter_run(c, rng, style)
    if style.counter_l_shape and counters:
        _l_counter(c, rng, counters[0])
    if fridge is None:
        w = uni(rng, 0.7, 0.9)
        for wall in walls_by(c, rng, "no_window"):
            r = try_wall(c, rng, wall, w, 0.7, 1.85, 0.05, 6)
            if r is None:
                continue
            if stove is not None and math.hypot((r[0] + r[2]) / 2 - stove.x, (r[1] + r[3]) / 2 - stove.y) < 1.2:
                continue
            add_floor(c, "refrigerator", r, uni(rng, 1.7, 1.9), facing_yaw(wall))
            break
    area = (c.plan.x1 - c.plan.x0) * (c.plan.y1 - c.plan.y0)
    if area > 16 and chance(rng, 0.3):
        island = try_free(c, rng, uni(rng, 1.2, 2.0), uni(rng, 0.8, 0.95), 1.0, 8)
        if island is not None:
            top = add_floor(c, "counter", island, 0.92, 0.0)
            for k in range(int(rng.integers(2, 4))):
                x = island[0] + (k + 0.5) * (island[2] - island[0]) / 3
                r = (x - 0.2, island[3] + 0.1, x + 0.2, island[3] + 0.5)
                if is_free(c, r, 0.05):
                    add_floor(c, "stool", r, 0.7, math.pi)
            if chance(rng, 0.3):
                small_on(c, rng, "vase", top)
    elif chance(rng, style.eat_in):
        dining_table(c, rng, style, small=True)
    if chance(rng, 0.25):
        against_wall(c, rng, "cabinet", uni(rng, 0.5, 0.9), uni(rng, 0.5, 0.6), uni(rng, 1.9, 2.2), "no_window")
    if chance(rng, 0.15):
        shelf_with_books(c, rng, books=1)
    if chance(rng, style.decor["plant"] * 0.7):
        floor_plant(c, rng)
    if chance(rng, style.decor["clock"]):
        clock(c, rng)
    if chance(rng, style.decor["picture"] * 0.3):
        picture(c, rng)
    if chance(rng, style.decor["curtain"] * 0.4):
        add_curtains(c, rng)


def _l_counter(c: Canvas, rng: np.random.Generator, first: Item) -> None:
    wall = wall_of(first)
    depth = first.d
    for side in rng.permutation([(wall + 1) % 4, (wall + 3) % 4]).tolist():
        w = uni(rng, 1.0, 2.2)
        lo, hi = wall_span(c.plan, side)
        near_lo = {0: 3, 1: 0, 2: 3, 3: 0}[side] == wall  # the run's wall is at this side's low end
        t = lo + depth + w / 2 + 0.001 if near_lo else hi - depth - w / 2 - 0.001
        r = try_wall(c, rng, side, w, depth, 0.92, 0.0, 2, (t,))
        if r is not None:
            counter = add_floor(c, "counter", r, first.h, facing_yaw(side))
            if chance(rng, 0.3):
                small_on(c, rng, "microwave", counter)
            return


def dining_table(c: Canvas, rng: np.random.Generator, style: Style, small: bool = False) -> Item | None:
    label = "table" if style.round_table or (small and chance(rng, 0.4)) else "dining_table"
    for scale in (1.0, 0.8, 0.65):
        length = (uni(rng, 1.0, 1.4) if small else uni(rng, 1.4, 2.0)) * scale
        depth = min(length, uni(rng, 0.8, 1.0)) if label == "dining_table" else length * uni(rng, 0.8, 1.0)
        table = table_group(c, rng, style, label, length, depth, uni(rng, 0.72, 0.77), 0.55, not small, 8)
        if table is not None:
            if chance(rng, style.decor["vase"]):
                small_on(c, rng, "vase", table)
            if chance(rng, 0.15):
                small_on(c, rng, "plant", table)
            return table
    return None


def living_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style)
    if chance(rng, style.fireplace):
        for wall in walls_by(c, rng, "no_window"):
            r = try_wall(c, rng, wall, uni(rng, 1.2, 1.6), uni(rng, 0.35, 0.5), 1.1, 0.3, 4)
            if r is not None:
                fire = add_floor(c, "fireplace", r, uni(rng, 1.0, 1.2), facing_yaw(wall))
                if chance(rng, 0.5):
                    small_on(c, rng, "vase" if chance(rng, 0.6) else "clock", fire)
                picture(c, rng, (wall,), fire.x if wall in (0, 2) else fire.y)
                break
    sofa = sofa_group(c, rng, style)
    if sofa is None:
        sofa = sofa_group(c, rng, style, 1.6)
    if sofa is not None and chance(rng, style.decor["picture"] + 0.2):
        picture(c, rng, (wall_of(sofa),), sofa.x if wall_of(sofa) in (0, 2) else sofa.y)
    if chance(rng, 0.6):
        shelf_with_books(c, rng, books=3)
    if chance(rng, 0.3):
        cab = against_wall(c, rng, "cabinet", uni(rng, 0.8, 1.6), uni(rng, 0.4, 0.5), uni(rng, 0.7, 1.0))
        if cab is not None and chance(rng, 0.5):
            lamp_on(c, rng, cab)
    if chance(rng, 0.2):
        s = uni(rng, 0.45, 0.5)
        against_wall(c, rng, "stool" if chance(rng, 0.5) else "chair", s, s, 0.5)
    for _ in range(2):
        if chance(rng, style.decor["plant"] * 0.8):
            floor_plant(c, rng)
    if chance(rng, style.decor["curtain"] + 0.15):
        add_curtains(c, rng)
    if chance(rng, style.decor["clock"] * 0.6):
        clock(c, rng)
    decor(c, rng, style, 0.6)


def dining_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style)
    dining_table(c, rng, style)
    if chance(rng, 0.6):
        side = against_wall(c, rng, "cabinet", uni(rng, 1.2, 1.8), uni(rng, 0.42, 0.5), uni(rng, 0.8, 0.95))
        if side is not None:
            if chance(rng, 0.4):
                lamp_on(c, rng, side)
            if chance(rng, style.decor["vase"]):
                small_on(c, rng, "vase", side)
            picture(c, rng, (wall_of(side),), side.x if wall_of(side) in (0, 2) else side.y)
    if chance(rng, 0.25):
        shelf_with_books(c, rng, books=1, depth=0.45)
    if chance(rng, 0.2):
        s = uni(rng, 0.3, 0.4)
        r = try_free(c, rng, s, s, 0.2, 6)
        if r is not None:
            add_floor(c, "lamp", r, uni(rng, 1.4, 1.7), 0.0)
    if chance(rng, style.decor["curtain"] + 0.1):
        add_curtains(c, rng)
    decor(c, rng, style)
