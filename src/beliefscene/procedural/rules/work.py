"""Rules of offices and schools: office, meeting room, staff lounge, classroom and library."""

from __future__ import annotations

import math

import numpy as np

from beliefscene.procedural.groups import (
    counter_run,
    desk_with_chair,
    sofa_group,
    table_group,
)
from beliefscene.procedural.openings import (
    add_curtains,
    books_on_shelf,
    chance,
    clock,
    floor_plant,
    lamp_on,
    picture,
    small_on,
    uni,
    wall_decor,
    windows_of,
)
from beliefscene.procedural.placement import (
    Canvas,
    Item,
    add_floor,
    facing_yaw,
    is_free,
    opposite,
    try_free,
    try_wall,
    wall_length,
    wall_rect,
    wall_span,
    walls_by,
)
from beliefscene.procedural.rules.living import dining_table
from beliefscene.procedural.rules.pieces import (
    against_wall,
    decor,
    doors_and_windows,
    shelf_with_books,
)
from beliefscene.procedural.style import Style


def office(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style)
    area = (c.plan.x1 - c.plan.x0) * (c.plan.y1 - c.plan.y0)
    desks = 1 if area < 18 else int(np.clip(area / 7.5, 2, 8))
    placed: list[Item] = []
    for k in range(desks):
        walls = walls_by(c, rng, style.desk_wall_rule if k == 0 else "longest")
        desk = desk_with_chair(c, rng, style, walls)
        if desk is None and desks > 1:
            r = try_free(c, rng, style.desk_width, style.desk_depth + style.chair_depth + 0.1, 0.4, 6)
            if r is not None:
                desk = add_floor(c, "desk", (r[0], r[1] + style.chair_depth + 0.1, r[2], r[3]), 0.75, math.pi)
                add_floor(c, "chair", (desk.x - 0.25, r[1], desk.x + 0.25, r[1] + style.chair_depth), 0.9, math.pi)
        if desk is None:
            continue
        placed.append(desk)
        if chance(rng, 0.75):
            small_on(c, rng, "tv", desk)
        if chance(rng, 0.4):
            lamp_on(c, rng, desk)
        if chance(rng, 0.3):
            small_on(c, rng, "book", desk)
    if placed and area < 18 and chance(rng, 0.4):
        for _ in range(int(rng.integers(1, 3))):
            against_wall(c, rng, "chair", 0.5, 0.5, 0.85)
    for _ in range(int(rng.integers(1, 3))):
        if chance(rng, 0.6):
            shelf_with_books(c, rng, books=3)
    if chance(rng, 0.45):
        cab = against_wall(c, rng, "cabinet", uni(rng, 0.45, 1.0), uni(rng, 0.45, 0.62), uni(rng, 0.7, 1.3))
        if cab is not None and chance(rng, 0.3):
            small_on(c, rng, "plant", cab)
    if chance(rng, 0.1):
        against_wall(c, rng, "sofa", uni(rng, 1.4, 1.9), 0.85, 0.85)
    if chance(rng, style.decor["curtain"] * 0.6):
        add_curtains(c, rng)
    decor(c, rng, style)


def meeting_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style)
    plan = c.plan
    long_side = max(plan.x1 - plan.x0, plan.y1 - plan.y0)
    table = None
    for scale in (0.6, 0.5, 0.4):
        table = table_group(c, rng, style, "table", long_side * scale, uni(rng, 1.0, 1.3), 0.74, 0.6, True, 6)
        if table is not None:
            break
    short_walls = [w for w in range(4) if wall_length(plan, w) < wall_length(plan, (w + 1) % 4) + 1e-6]
    if chance(rng, 0.8):
        wall_decor(c, rng, "tv", uni(rng, 1.2, 1.8), 0.8, 1.0, tuple(short_walls), None, 8)
    if chance(rng, 0.3):
        against_wall(c, rng, "cabinet", uni(rng, 0.8, 1.6), 0.45, 0.9)
    if chance(rng, 0.3):
        against_wall(c, rng, "counter", uni(rng, 1.0, 2.0), 0.55, 0.9)
    if table is not None and chance(rng, 0.2):
        small_on(c, rng, "vase", table)
    if chance(rng, 0.5):
        clock(c, rng)
    if chance(rng, style.decor["curtain"]):
        add_curtains(c, rng)
    decor(c, rng, style)


def lounge(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """A staff room / break room: kitchenette, a seating group and a table with chairs."""
    doors_and_windows(c, rng, style, sill=1.0)
    if chance(rng, 0.75):
        counter_run(c, rng, style, appliances=False, min_length=1.2)
        if chance(rng, 0.8):
            against_wall(c, rng, "refrigerator", 0.7, 0.7, 1.8)
    sofa_group(c, rng, style, uni(rng, 1.6, 2.2))
    dining_table(c, rng, style, small=True)
    if chance(rng, 0.3):
        shelf_with_books(c, rng, books=2)
    for _ in range(2):
        if chance(rng, style.decor["plant"]):
            floor_plant(c, rng)
    if chance(rng, 0.6):
        clock(c, rng)
    decor(c, rng, style, 0.5)


def _front_wall(c: Canvas, style: Style) -> int:
    plan = c.plan
    walls = sorted(range(4), key=lambda w: wall_length(plan, w), reverse=not style.class_front_short)
    windows = {w for w, *_ in windows_of(c)}
    no_window = [w for w in walls if w not in windows]
    return (no_window or walls)[0] if not style.class_front_short else walls[0]


def classroom(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """Rows of student desks with chairs facing the front wall, the teacher's desk at the front."""
    doors_and_windows(c, rng, style, per_wall=5)
    plan = c.plan
    front = _front_wall(c, style)
    lo, hi = wall_span(plan, front)
    depth_room = plan.y1 - plan.y0 if front in (0, 2) else plan.x1 - plan.x0
    if style.class_display:
        wall_decor(c, rng, "tv", uni(rng, 1.4, 2.0), uni(rng, 0.9, 1.2), 1.0, (front,), (lo + hi) / 2, 3)
    td = desk_with_chair_teacher(c, rng, style, front)
    if td is not None and chance(rng, 0.3):
        lamp_on(c, rng, td)
    desk_w, desk_d = style.class_desk_width, 0.55
    seats = 2 if desk_w >= 1.2 else 1
    row_pitch = desk_d + style.chair_depth + style.class_row_gap
    col_pitch = desk_w + style.class_aisle
    start = uni(rng, 1.8, 2.2)
    rows = int((depth_room - start - 0.5 + style.class_row_gap) / row_pitch)
    cols = int((hi - lo - 1.0 + style.class_aisle) / col_pitch)
    margin = (hi - lo - (cols * col_pitch - style.class_aisle)) / 2
    back_yaw = facing_yaw(opposite(front))
    for row in range(rows):
        offset = start + row * row_pitch
        for col in range(cols):
            t = lo + margin + col * col_pitch + desk_w / 2
            desk = wall_rect(plan, front, t, desk_w, desk_d, offset)
            if not is_free(c, desk, 0.05):
                continue
            add_floor(c, "desk", desk, 0.74, facing_yaw(front))
            for s in range(seats):
                ct = t - desk_w / 2 + (s + 0.5) * desk_w / seats
                chair = wall_rect(plan, front, ct, 0.44, style.chair_depth, offset + desk_d + 0.05)
                if is_free(c, chair, 0.02):
                    add_floor(c, "chair", chair, 0.8, back_yaw)
    back = opposite(front)
    for _ in range(int(rng.integers(1, 4))):
        label = "shelf" if chance(rng, 0.6) else "cabinet"
        r = try_wall(c, rng, back, uni(rng, 0.8, 1.6), 0.4, 1.2, 0.1, 4)
        if r is not None:
            item = add_floor(c, label, r, uni(rng, 1.0, 1.8), facing_yaw(back))
            if label == "shelf":
                books_on_shelf(c, rng, item, int(rng.integers(1, 4)))
    if chance(rng, 0.8):
        clock(c, rng, (back, front))
    for _ in range(int(rng.integers(0, 4))):
        if chance(rng, style.decor["picture"] + 0.2):
            picture(c, rng, ((front + 1) % 4, (front + 3) % 4, back))
    if chance(rng, 0.2):
        against_wall(c, rng, "sink", 0.55, 0.45, 0.86)
    if chance(rng, style.decor["plant"]):
        floor_plant(c, rng)
    if chance(rng, style.decor["curtain"] + 0.2):
        add_curtains(c, rng)


def desk_with_chair_teacher(c: Canvas, rng: np.random.Generator, style: Style, front: int) -> Item | None:
    """The teacher's desk about a metre off the front wall, chair between it and the wall."""
    plan = c.plan
    lo, hi = wall_span(plan, front)
    w = uni(rng, 1.2, 1.6)
    for t in rng.permutation([lo + 0.6 + w / 2, hi - 0.6 - w / 2, (lo + hi) / 2 + 1.5]).tolist():
        off = uni(rng, 0.8, 1.0)
        desk = wall_rect(plan, front, t, w, 0.7, off)
        chair = wall_rect(plan, front, t, 0.5, 0.5, off - 0.55)
        if is_free(c, desk, 0.1) and is_free(c, chair, 0.02):
            item = add_floor(c, "desk", desk, 0.75, facing_yaw(opposite(front)))
            add_floor(c, "chair", chair, 0.9, facing_yaw(front))
            return item
    return None


def library(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style)
    for _ in range(int(rng.integers(3, 8))):
        shelf = against_wall(c, rng, "shelf", uni(rng, 1.0, 2.0), uni(rng, 0.35, 0.5), uni(rng, 1.6, 2.2), "no_window")
        if shelf is not None:
            books_on_shelf(c, rng, shelf, int(rng.integers(2, 5)))
    for _ in range(int(rng.integers(2, 5))):
        table = table_group(
            c, rng, style, "table", uni(rng, 1.2, 2.0), uni(rng, 0.8, 1.0), 0.74, 0.7, False, 6, centre=False
        )
        if table is not None and chance(rng, 0.3):
            lamp_on(c, rng, table)
    desk_with_chair(c, rng, style, walls_by(c, rng, "far_from_door"))
    if chance(rng, 0.3):
        sofa_group(c, rng, style, 1.8)
    if chance(rng, 0.7):
        clock(c, rng)
    decor(c, rng, style)
