"""Rules of hotels and wellness centres: guest room, gym, spa (sauna, treatment and relaxation rooms), bar and
changing room. None of their machines (treadmills, weights, sauna stoves) is a class of the label space, so
the rooms hold what is: benches, mirrors, screens, lockers (``cabinet``), loungers (``chair``), a massage
table (``table``), a bar counter with stools."""

from __future__ import annotations

import math

import numpy as np

from beliefscene.procedural.groups import counter_run, desk_with_chair, sofa_group, table_group
from beliefscene.procedural.openings import (
    add_curtains,
    add_doors,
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
from beliefscene.procedural.rules.living import bedroom
from beliefscene.procedural.rules.pieces import against_wall, decor, doors_and_windows, wall_of
from beliefscene.procedural.rules.washrooms import public_toilet
from beliefscene.procedural.style import Style


def _area(c: Canvas) -> float:
    return (c.plan.x1 - c.plan.x0) * (c.plan.y1 - c.plan.y0)


def _free_floor(c: Canvas, rng: np.random.Generator, label: str, w: float, d: float, h: float, gap: float) -> bool:
    """One object of ``w`` x ``d`` m (either way round) anywhere on the free floor, ``gap`` m clear."""
    along_x = chance(rng, 0.5)
    r = try_free(c, rng, w if along_x else d, d if along_x else w, gap, 12)
    if r is None:
        return False
    add_floor(c, label, r, h, 0.0 if along_x else math.pi / 2)
    return True


def guest_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """A hotel bedroom: the bedroom's bed group and storage, plus the desk, a screen and an easy chair."""
    bedroom(c, rng, style)
    if chance(rng, 0.8):
        desk = desk_with_chair(c, rng, style, walls_by(c, rng, "window"), uni(rng, 0.9, 1.3))
        if desk is not None and chance(rng, 0.5):
            lamp_on(c, rng, desk)
    if not any(item.label == "tv" for item in c.items) and chance(rng, 0.9):
        wall_decor(c, rng, "tv", uni(rng, 0.8, 1.2), uni(rng, 0.5, 0.7), uni(rng, 1.0, 1.2))
    if chance(rng, 0.5):
        against_wall(c, rng, "chair", 0.7, 0.7, 0.85, "window")
    if chance(rng, 0.4):
        against_wall(c, rng, "bench", uni(rng, 0.6, 0.9), 0.45, 0.45)  # the luggage rack


def gym(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """A fitness room or exercise studio: a mirror wall, screens, weight benches, racks and lockers."""
    doors_and_windows(c, rng, style)
    windows = {w for w, *_ in windows_of(c)}
    walls = sorted(range(4), key=lambda w: (w in windows, -wall_length(c.plan, w)))
    mirror_wall = walls[0]
    lo, hi = wall_span(c.plan, mirror_wall)
    panel = uni(rng, 1.0, 1.6)
    for k in range(int((hi - lo - 0.4) / (panel + 0.05))):
        wall_decor(
            c, rng, "mirror", panel, uni(rng, 1.6, 2.0), 0.3, (mirror_wall,), lo + 0.2 + (k + 0.5) * (panel + 0.05), 1
        )
    for _ in range(int(rng.integers(1, 4))):
        if chance(rng, 0.6):
            wall_decor(c, rng, "tv", uni(rng, 1.0, 1.5), uni(rng, 0.6, 0.85), uni(rng, 1.8, 2.1), tuple(walls[1:]))
    area = _area(c)
    for _ in range(int(np.clip(area / rng.uniform(10.0, 18.0), 1, 10))):
        _free_floor(c, rng, "bench", uni(rng, 0.45, 0.6), uni(rng, 1.1, 1.4), uni(rng, 0.42, 0.5), 0.7)
    for _ in range(int(rng.integers(1, 4))):
        against_wall(c, rng, "shelf", uni(rng, 1.0, 2.0), uni(rng, 0.4, 0.6), uni(rng, 0.9, 1.4), "no_window")
    if chance(rng, 0.4):
        against_wall(c, rng, "cabinet", uni(rng, 0.9, 2.4), uni(rng, 0.45, 0.55), uni(rng, 1.8, 2.0), "no_window")
    if chance(rng, 0.5):
        towels = against_wall(c, rng, "shelf", uni(rng, 0.6, 1.0), 0.4, uni(rng, 1.0, 1.6), "no_window")
        if towels is not None:
            small_on(c, rng, "towel", towels)
    if chance(rng, 0.25):
        against_wall(c, rng, "sink", 0.5, 0.4, 0.85)  # a drinking fountain
    if chance(rng, 0.8):
        clock(c, rng)
    if chance(rng, style.decor["plant"]):
        floor_plant(c, rng)


def spa(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """By size: a sauna or steam room (tiered benches), a treatment room (massage table), a relaxation room."""
    area = _area(c)
    if area < 9.0:
        add_doors(c)
        for wall in walls_by(c, rng, "far_from_door")[: 2 if chance(rng, 0.6) else 3]:
            lo, hi = wall_span(c.plan, wall)
            depth = uni(rng, 0.5, 0.65)
            for length in (hi - lo - 0.1, 0.6 * (hi - lo), 1.0):
                r = try_wall(c, rng, wall, length, depth, 0.9, 0.02, 4)
                if r is not None:
                    add_floor(c, "bench", r, uni(rng, 0.42, 0.95), facing_yaw(wall))
                    break
        if chance(rng, 0.5):
            clock(c, rng)  # the sand timer on the wall
        if chance(rng, 0.4):
            wall_decor(c, rng, "towel", 0.3, 0.5, 1.1)
        return
    if area < 16.0:
        doors_and_windows(c, rng, style, sill=1.2)
        table = try_free(c, rng, *((0.7, 1.9) if chance(rng, 0.5) else (1.9, 0.7)), 0.6, 12)
        if table is not None:
            add_floor(c, "table", table, 0.75, 0.0 if table[2] - table[0] > table[3] - table[1] else math.pi / 2)
        against_wall(c, rng, "stool", 0.4, 0.4, 0.5)
        cab = against_wall(c, rng, "cabinet", uni(rng, 0.6, 1.2), 0.45, uni(rng, 0.85, 1.0), "no_window")
        if cab is not None:
            small_on(c, rng, "towel", cab)
            if chance(rng, 0.5):
                lamp_on(c, rng, cab)
        if chance(rng, 0.5):
            against_wall(c, rng, "sink", 0.5, 0.42, 0.86)
        if chance(rng, 0.6):
            wall_decor(c, rng, "mirror", 0.5, 0.8, 1.1)
        if chance(rng, 0.4):
            against_wall(c, rng, "chair", 0.5, 0.5, 0.85)
        decor(c, rng, style, 0.8)
        return
    doors_and_windows(c, rng, style)
    if chance(rng, 0.3):  # a whirlpool
        r = try_free(c, rng, uni(rng, 1.8, 2.4), uni(rng, 1.8, 2.4), 0.8, 8)
        if r is not None:
            add_floor(c, "bathtub", r, 0.8, 0.0)
    for _ in range(int(np.clip(area / 5.0, 2, 8))):
        lounger = against_wall(c, rng, "chair", 0.7, uni(rng, 1.8, 2.0), 0.5)  # head to the wall
        if lounger is not None and chance(rng, 0.4):
            side = try_wall(c, rng, wall_of(lounger), 0.4, 0.4, 0.5, 0.02, 4)
            if side is not None:
                add_floor(c, "table", side, 0.45, lounger.yaw)
    if chance(rng, 0.5):
        shelf = against_wall(c, rng, "shelf", uni(rng, 0.8, 1.4), 0.4, uni(rng, 1.2, 1.8), "no_window")
        if shelf is not None:
            small_on(c, rng, "towel", shelf)
    for _ in range(int(rng.integers(1, 4))):
        if chance(rng, style.decor["plant"] + 0.3):
            floor_plant(c, rng)
    if chance(rng, 0.5):
        add_curtains(c, rng)
    decor(c, rng, style)


def bar(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """A bar or cafe: the bar counter with stools in front, bottles' shelves behind, tables with chairs."""
    doors_and_windows(c, rng, style)
    counters, _, fridge = counter_run(c, rng, style, appliances=False, min_length=2.0)
    if counters and fridge is None and chance(rng, 0.6):
        against_wall(c, rng, "refrigerator", 0.6, 0.6, 0.9)
    if counters:  # a bar in front of the back counter, the stools on the guests' side
        wall = wall_of(counters[0])
        ends = [(k.x if wall in (0, 2) else k.y) + s * k.w / 2 for k in counters for s in (-1, 1)]
        t0, t1 = min(ends), max(ends)
        gap, depth = uni(rng, 0.9, 1.1), 0.55
        front = wall_rect(c.plan, wall, (t0 + t1) / 2, t1 - t0, depth, counters[0].d + gap)
        if is_free(c, front, 0.05):
            add_floor(c, "counter", front, 1.05, counters[0].yaw)
            seats = int((t1 - t0) / 0.6)
            for k in range(seats):
                t = t0 + (k + 0.5) * (t1 - t0) / seats
                stool = wall_rect(c.plan, wall, t, 0.4, 0.4, counters[0].d + gap + depth + 0.15)
                if is_free(c, stool, 0.05):
                    add_floor(c, "stool", stool, 0.75, facing_yaw(opposite(wall)))
    for _ in range(int(rng.integers(1, 3))):
        shelf = against_wall(c, rng, "shelf", uni(rng, 1.0, 2.0), 0.35, uni(rng, 1.4, 2.1), "no_window")
        if shelf is not None and chance(rng, 0.3):
            small_on(c, rng, "vase", shelf)
    for _ in range(int(np.clip(_area(c) / 12.0, 1, 6))):
        table = table_group(
            c, rng, style, "table", uni(rng, 0.7, 1.2), uni(rng, 0.7, 0.8), 0.75, 0.4, False, 6, centre=False
        )
        if table is not None and chance(rng, 0.3):
            small_on(c, rng, "vase", table)
    if chance(rng, 0.4):
        sofa_group(c, rng, style, uni(rng, 1.6, 2.2))
    if chance(rng, 0.6):
        wall_decor(c, rng, "tv", uni(rng, 1.0, 1.5), uni(rng, 0.6, 0.85), uni(rng, 1.6, 1.9))
    for _ in range(int(rng.integers(1, 4))):
        picture(c, rng)
    if chance(rng, style.decor["curtain"]):
        add_curtains(c, rng)
    decor(c, rng, style)


def changing_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """A wellness centre's changing room: lockers and benches, a row of showers, toilets and sinks."""
    public_toilet(c, rng, style, int(rng.integers(1, 4)))
    walls = walls_by(c, rng, "far_from_door")
    for wall in walls:
        lo, hi = wall_span(c.plan, wall)
        for k in range(int((hi - lo - 0.3) / 1.05)):
            r = wall_rect(c.plan, wall, lo + 0.15 + (k + 0.5) * 1.05, 0.95, 0.95)
            if is_free(c, r, 0.05) and k < 5:
                add_floor(c, "shower", r, 2.0, facing_yaw(wall))
        if any(item.label == "shower" for item in c.items):
            break
    benches = [_free_floor(c, rng, "bench", uni(rng, 0.35, 0.45), uni(rng, 1.2, 2.0), 0.45, 0.45)
               for _ in range(int(np.clip(_area(c) / 10.0, 1, 4)))]  # fmt: skip
    if not any(benches):
        against_wall(c, rng, "bench", uni(rng, 1.0, 1.6), 0.4, 0.45)
    for _ in range(int(rng.integers(2, 5))):
        against_wall(c, rng, "cabinet", uni(rng, 0.9, 2.4), uni(rng, 0.45, 0.55), uni(rng, 1.8, 2.0), "no_window")
    for _ in range(int(rng.integers(1, 4))):
        wall_decor(c, rng, "towel", uni(rng, 0.3, 0.45), uni(rng, 0.4, 0.6), uni(rng, 0.9, 1.1))
    if chance(rng, 0.5):
        clock(c, rng)
