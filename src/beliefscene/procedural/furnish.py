"""Commonsense furnishing rules, one function per room type: ``rule(canvas, rng, style)``.

Every rule first adds the room's doors and windows, then its anchor furniture (bed, counter run,
sofa, desks, toilet ...), then the dependent objects (nightstands, chairs, lamps, cushions) and
decor. Floor objects never overlap and keep clear of door swings; thin wall objects (window, door,
picture, mirror, curtain, towel, clock, wall tv or cabinet) only hang above low furniture.
Classroom boards are left out: no class of the label space is a board (see ``docs``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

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
    windows_of,
)
from beliefscene.procedural.placement import (
    Canvas,
    Item,
    add_floor,
    add_on,
    add_wall_item,
    corner_centres,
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
from beliefscene.procedural.style import Style

Rule = Callable[[Canvas, np.random.Generator, Style], None]


def _snapshot(c: Canvas) -> tuple[int, int, int, int]:
    return len(c.floor), len(c.items), len(c.wall_items), len(c.keepout)


def _restore(c: Canvas, snap: tuple[int, int, int, int]) -> None:
    del c.floor[snap[0] :], c.items[snap[1] :], c.wall_items[snap[2] :], c.keepout[snap[3] :]


def _against_wall(
    c: Canvas, rng: np.random.Generator, label: str, w: float, d: float, h: float, rule: str = "longest"
) -> Item | None:
    """A piece of furniture against the first wall (by ``rule``) with room for it."""
    for wall in walls_by(c, rng, rule):
        r = try_wall(c, rng, wall, w, d, h, 0.1, 5)
        if r is not None:
            return add_floor(c, label, r, h, facing_yaw(wall))
    return None


def _shelf(c: Canvas, rng: np.random.Generator, books: int = 2, depth: float | None = None) -> Item | None:
    shelf = _against_wall(
        c, rng, "shelf", uni(rng, 0.6, 1.4), depth or uni(rng, 0.28, 0.4), uni(rng, 1.2, 2.1), "no_window"
    )
    if shelf is not None and books:
        books_on_shelf(c, rng, shelf, int(rng.integers(1, books + 1)))
    return shelf


def _wall_of(item: Item) -> int:
    """The wall an against-wall object stands on (from its yaw)."""
    return round(item.yaw / (math.pi / 2)) % 4


def _decor(c: Canvas, rng: np.random.Generator, style: Style, scale: float = 1.0) -> None:
    """Plants by windows, pictures, a clock and curtains at the style's rates."""
    p = style.decor
    if chance(rng, p["plant"] * scale):
        floor_plant(c, rng)
    for _ in range(int(rng.integers(0, 3))):
        if chance(rng, p["picture"] * scale):
            picture(c, rng)
    if chance(rng, p["clock"] * scale * 0.5):
        clock(c, rng)


def _openings(c: Canvas, rng: np.random.Generator, style: Style, **window: float) -> None:
    add_doors(c)
    add_windows(c, rng, style, **window)  # type: ignore[arg-type]


def bedroom(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style)
    area = (c.plan.x1 - c.plan.x0) * (c.plan.y1 - c.plan.y0)
    double = (area >= 10.0 and chance(rng, 0.85)) or chance(rng, 0.3)
    width = style.bed_width if double else float(rng.choice([0.9, 1.0, 1.2]))
    snap = _snapshot(c)
    bed = bed_group(c, rng, style, width)
    if bed is None:  # the door keep-outs left no wall: drop them (never a bedroom without a bed)
        _restore(c, snap)
        keep, c.keepout = c.keepout, []
        bed = bed_group(c, rng, style, 0.9)
        c.keepout = keep
    if bed is not None:
        picture(c, rng, (_wall_of(bed),), bed.x if _wall_of(bed) in (0, 2) else bed.y)
        if chance(rng, 0.15):
            r = wall_rect(
                c.plan, _wall_of(bed), bed.x if _wall_of(bed) in (0, 2) else bed.y, bed.w * 0.8, 0.4, bed.d + 0.05
            )
            if is_free(c, r, 0.05):
                add_floor(c, "bench", r, 0.45, bed.yaw)
    if chance(rng, style.wardrobe):
        _against_wall(
            c, rng, "cabinet", uni(rng, 1.0, 2.0) * style.scale, uni(rng, 0.55, 0.62), uni(rng, 1.9, 2.2), "no_window"
        )
    if chance(rng, 0.6):
        chest = _against_wall(c, rng, "chest_of_drawers", uni(rng, 0.8, 1.2), uni(rng, 0.42, 0.5), uni(rng, 0.75, 1.0))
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
                    (_wall_of(chest),),
                    chest.x if _wall_of(chest) in (0, 2) else chest.y,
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
        _shelf(c, rng)
    if chance(rng, 0.2):
        s = uni(rng, 0.6, 0.8)
        _against_wall(c, rng, "chair", s, s, 0.9)
    if chance(rng, style.decor["mirror"] * 0.4):
        wall_decor(c, rng, "mirror", uni(rng, 0.4, 0.6), uni(rng, 1.2, 1.6), uni(rng, 0.3, 0.5))
    if chance(rng, style.decor["curtain"] + 0.1):
        add_curtains(c, rng)
    _decor(c, rng, style)


def kitchen(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style, sill=uni(rng, 1.0, 1.15))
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
        _dining_table(c, rng, style, small=True)
    if chance(rng, 0.25):
        _against_wall(c, rng, "cabinet", uni(rng, 0.5, 0.9), uni(rng, 0.5, 0.6), uni(rng, 1.9, 2.2), "no_window")
    if chance(rng, 0.15):
        _shelf(c, rng, books=1)
    if chance(rng, style.decor["plant"] * 0.7):
        floor_plant(c, rng)
    if chance(rng, style.decor["clock"]):
        clock(c, rng)
    if chance(rng, style.decor["picture"] * 0.3):
        picture(c, rng)
    if chance(rng, style.decor["curtain"] * 0.4):
        add_curtains(c, rng)


def _l_counter(c: Canvas, rng: np.random.Generator, first: Item) -> None:
    wall = _wall_of(first)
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


def _dining_table(c: Canvas, rng: np.random.Generator, style: Style, small: bool = False) -> Item | None:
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
    _openings(c, rng, style)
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
        picture(c, rng, (_wall_of(sofa),), sofa.x if _wall_of(sofa) in (0, 2) else sofa.y)
    if chance(rng, 0.6):
        _shelf(c, rng, books=3)
    if chance(rng, 0.3):
        cab = _against_wall(c, rng, "cabinet", uni(rng, 0.8, 1.6), uni(rng, 0.4, 0.5), uni(rng, 0.7, 1.0))
        if cab is not None and chance(rng, 0.5):
            lamp_on(c, rng, cab)
    if chance(rng, 0.2):
        s = uni(rng, 0.45, 0.5)
        _against_wall(c, rng, "stool" if chance(rng, 0.5) else "chair", s, s, 0.5)
    for _ in range(2):
        if chance(rng, style.decor["plant"] * 0.8):
            floor_plant(c, rng)
    if chance(rng, style.decor["curtain"] + 0.15):
        add_curtains(c, rng)
    if chance(rng, style.decor["clock"] * 0.6):
        clock(c, rng)
    _decor(c, rng, style, 0.6)


def dining_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style)
    _dining_table(c, rng, style)
    if chance(rng, 0.6):
        side = _against_wall(c, rng, "cabinet", uni(rng, 1.2, 1.8), uni(rng, 0.42, 0.5), uni(rng, 0.8, 0.95))
        if side is not None:
            if chance(rng, 0.4):
                lamp_on(c, rng, side)
            if chance(rng, style.decor["vase"]):
                small_on(c, rng, "vase", side)
            picture(c, rng, (_wall_of(side),), side.x if _wall_of(side) in (0, 2) else side.y)
    if chance(rng, 0.25):
        _shelf(c, rng, books=1, depth=0.45)
    if chance(rng, 0.2):
        s = uni(rng, 0.3, 0.4)
        r = try_free(c, rng, s, s, 0.2, 6)
        if r is not None:
            add_floor(c, "lamp", r, uni(rng, 1.4, 1.7), 0.0)
    if chance(rng, style.decor["curtain"] + 0.1):
        add_curtains(c, rng)
    _decor(c, rng, style)


def _toilet(c: Canvas, rng: np.random.Generator, clearance: float = 0.2) -> Item | None:
    w, d = uni(rng, 0.38, 0.44), uni(rng, 0.62, 0.72)
    for wall in walls_by(c, rng, "far_from_door"):
        r = try_wall(c, rng, wall, w + 2 * clearance, d, 0.8, 0.05, 6)
        if r is not None:
            inner = (
                (r[0] + clearance, r[1], r[2] - clearance, r[3])
                if wall in (0, 2)
                else (r[0], r[1] + clearance, r[2], r[3] - clearance)
            )
            return add_floor(c, "toilet", inner, uni(rng, 0.72, 0.8), facing_yaw(wall))
    return None


def _sink(c: Canvas, rng: np.random.Generator, style: Style, vanity: bool) -> Item | None:
    """A sink (on a vanity counter or a pedestal) with a mirror above it and maybe a towel beside."""
    width = uni(rng, 0.6, 1.4) if vanity else uni(rng, 0.45, 0.6)
    for w in (width, 0.6, 0.45):
        for wall in walls_by(c, rng, "no_window"):
            d = uni(rng, 0.48, 0.56) if vanity else uni(rng, 0.4, 0.5)
            r = try_wall(c, rng, wall, w, d, 0.86, 0.1, 5)
            if r is None:
                continue
            yaw = facing_yaw(wall)
            t = (r[0] + r[2]) / 2 if wall in (0, 2) else (r[1] + r[3]) / 2
            if vanity and w >= 0.6:
                counter = add_floor(c, "counter", r, 0.85, yaw)
                sr = wall_rect(c.plan, wall, t + uni(rng, -0.1, 0.1) * (w - 0.5), 0.5, 0.4, 0.06)
                sink = add_on(
                    c,
                    "sink",
                    (sr[0] + sr[2]) / 2,
                    (sr[1] + sr[3]) / 2,
                    counter.z + counter.h / 2 - 0.15,
                    (0.5, 0.4, 0.18),
                    yaw,
                )
            else:
                sink = add_floor(c, "sink", r, uni(rng, 0.82, 0.9), yaw)
            if chance(rng, 0.9):
                wall_decor(c, rng, "mirror", min(w, uni(rng, 0.5, 1.0)), uni(rng, 0.6, 0.9), 1.1, (wall,), t)
            if chance(rng, style.decor["towel"] + 0.3):
                for side in (t - w / 2 - 0.3, t + w / 2 + 0.3):
                    if wall_decor(
                        c, rng, "towel", uni(rng, 0.3, 0.45), uni(rng, 0.4, 0.6), uni(rng, 0.8, 1.0), (wall,), side, 1
                    ):
                        break
            return sink
    return None


def _bath_and_shower(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    plan = c.plan
    short = min(plan.x1 - plan.x0, plan.y1 - plan.y0)
    area = (plan.x1 - plan.x0) * (plan.y1 - plan.y0)
    kinds = {"tub": ["bathtub"], "shower": ["shower"], "both": ["bathtub", "shower"]}[style.bath]
    if area < 4.5 and len(kinds) == 2:
        kinds = kinds[:1]
    for label in kinds:
        if label == "bathtub":
            length = min(uni(rng, 1.5, 1.8), short) if short >= 1.5 else uni(rng, 1.5, 1.7)
            w, d, h = length, uni(rng, 0.7, 0.8), uni(rng, 0.55, 0.62)
        else:
            w = d = uni(rng, 0.8, 1.0)
            h = 2.0
        for wall in walls_by(c, rng, "far_from_door"):
            r = try_wall(c, rng, wall, w, d, h if label == "shower" else 0.6, 0.05, 4, corner_centres(c, wall, w))
            if r is None:
                continue
            item = add_floor(c, label, r, h, facing_yaw(wall))
            if chance(rng, style.decor["towel"] + 0.2):
                t = item.x if wall in (0, 2) else item.y
                for side in rng.permutation([t - w / 2 - 0.3, t + w / 2 + 0.3]).tolist():
                    if wall_decor(
                        c, rng, "towel", uni(rng, 0.3, 0.5), uni(rng, 0.4, 0.7), uni(rng, 0.9, 1.2), (wall,), side, 1
                    ):
                        break
            break


def bathroom(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style, sill=uni(rng, 1.2, 1.5), width=uni(rng, 0.5, 0.9), height=uni(rng, 0.6, 0.9))
    snap = _snapshot(c)
    for attempt in range(4):
        if attempt < 2:
            _bath_and_shower(c, rng, style)
        toilet = _toilet(c, rng, 0.2 if attempt < 3 else 0.05)
        sink = _sink(c, rng, style, style.vanity and attempt < 2)
        if toilet is not None and sink is not None:
            break
        _restore(c, snap)
        if attempt == 2:  # door keep-outs are what is left to give up
            c.keepout = []
    if chance(rng, 0.3):
        _against_wall(c, rng, "cabinet", uni(rng, 0.35, 0.6), uni(rng, 0.3, 0.4), uni(rng, 0.8, 1.9), "no_window")
    if chance(rng, 0.12):
        _against_wall(c, rng, "shelf", uni(rng, 0.4, 0.7), uni(rng, 0.25, 0.35), uni(rng, 1.0, 1.8), "no_window")
    if chance(rng, 0.1):
        _against_wall(c, rng, "stool", 0.35, 0.35, 0.45)
    if chance(rng, style.decor["plant"] * 0.35):
        floor_plant(c, rng)
    if chance(rng, style.decor["picture"] * 0.3):
        picture(c, rng)
    if windows_of(c) and chance(rng, style.decor["curtain"] * 0.3):
        add_curtains(c, rng)


def toilet_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style, sill=uni(rng, 1.3, 1.6), width=uni(rng, 0.4, 0.7), height=uni(rng, 0.5, 0.8))
    if _toilet(c, rng, 0.15) is None:
        keep, c.keepout = c.keepout, []
        _toilet(c, rng, 0.05)
        c.keepout = keep
    if chance(rng, 0.65):
        _sink(c, rng, style, False)
    elif chance(rng, style.decor["towel"]):
        wall_decor(c, rng, "towel", 0.3, 0.4, 0.9)
    if chance(rng, style.decor["picture"] * 0.3):
        picture(c, rng)
    if chance(rng, style.decor["plant"] * 0.2):
        floor_plant(c, rng)


def public_toilet(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """Office and school toilets: a row of toilets on one wall, sinks with mirrors on another."""
    _openings(c, rng, style, sill=uni(rng, 1.5, 1.8), width=uni(rng, 0.6, 1.0), height=0.6)
    walls = walls_by(c, rng, "far_from_door")
    stall = uni(rng, 0.85, 1.0)
    placed = 0
    for wall in walls[:2]:
        lo, hi = wall_span(c.plan, wall)
        for k in range(int((hi - lo - 0.2) / stall)):
            t = lo + 0.1 + (k + 0.5) * stall
            r = wall_rect(c.plan, wall, t, 0.42, 0.68)
            if is_free(c, r, 0.1):
                add_floor(c, "toilet", r, 0.78, facing_yaw(wall))
                placed += 1
        if placed:
            sink_walls = [w for w in walls if w != wall]
            break
    else:
        sink_walls = walls
    if not placed:
        _toilet(c, rng, 0.1)
    for _ in range(int(rng.integers(1, 4))):
        for wall in sink_walls:
            spot = try_wall(c, rng, wall, 0.55, 0.45, 0.86, 0.15, 4)
            if spot is not None:
                sink = add_floor(c, "sink", spot, 0.86, facing_yaw(wall))
                wall_decor(c, rng, "mirror", 0.5, 0.7, 1.15, (wall,), sink.x if wall in (0, 2) else sink.y, 1)
                break
    if chance(rng, 0.5):
        wall_decor(c, rng, "towel", 0.3, 0.4, 0.9)


def closet(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    add_doors(c)
    for _ in range(int(rng.integers(1, 3))):
        shelf = _against_wall(c, rng, "shelf", uni(rng, 0.6, 1.6), uni(rng, 0.3, 0.5), uni(rng, 1.6, 2.2))
        if shelf is not None and chance(rng, 0.3):
            books_on_shelf(c, rng, shelf, 1)
        if shelf is not None and chance(rng, 0.15):
            small_on(c, rng, "towel", shelf)
    if chance(rng, 0.4):
        label = "chest_of_drawers" if chance(rng, 0.5) else "cabinet"
        _against_wall(c, rng, label, uni(rng, 0.6, 1.0), uni(rng, 0.4, 0.55), uni(rng, 0.8, 1.9))
    if chance(rng, style.decor["mirror"] * 0.3):
        wall_decor(c, rng, "mirror", 0.5, 1.3, 0.4)


def laundry_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style, sill=1.1)
    counters, _, _ = counter_run(c, rng, style, appliances=False, min_length=0.9)
    if not counters and chance(rng, 0.5):
        _against_wall(c, rng, "sink", 0.55, 0.45, 0.86)
    if chance(rng, 0.5):
        _against_wall(c, rng, "cabinet", uni(rng, 0.5, 1.0), uni(rng, 0.4, 0.6), uni(rng, 0.9, 2.0))
    if chance(rng, 0.4):
        shelf = _shelf(c, rng, books=0)
        if shelf is not None and chance(rng, 0.5):
            small_on(c, rng, "towel", shelf)
    if chance(rng, style.decor["towel"] * 0.6):
        wall_decor(c, rng, "towel", 0.4, 0.5, 1.0)
    if chance(rng, 0.1):
        _against_wall(c, rng, "stool", 0.35, 0.35, 0.5)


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
        _shelf(c, rng, books=0, depth=uni(rng, 0.4, 0.6))
    if chance(rng, 0.5):
        _against_wall(c, rng, "cabinet", uni(rng, 0.8, 1.6), uni(rng, 0.45, 0.6), uni(rng, 0.9, 2.0))
    if chance(rng, 0.45):
        bench = _against_wall(c, rng, "table", uni(rng, 1.2, 2.0), uni(rng, 0.6, 0.75), 0.9)
        if bench is not None and chance(rng, 0.5):
            _against_wall(c, rng, "stool", 0.35, 0.35, 0.65)
    if chance(rng, 0.15):
        _against_wall(c, rng, "refrigerator", 0.75, 0.7, 1.8)
    if chance(rng, 0.15):
        _against_wall(c, rng, "bench", uni(rng, 1.0, 1.5), 0.4, 0.45)


def hallway(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style, per_wall=1)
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
        item = _against_wall(
            c, rng, label, uni(rng, 0.6, 1.4), d, uni(rng, 0.8, 2.0) if label == "shelf" else uni(rng, 0.75, 0.95)
        )
        if item is not None and label == "cabinet" and chance(rng, 0.4):
            (lamp_on if chance(rng, 0.4) else lambda cc, rr, b: small_on(cc, rr, "vase", b))(c, rng, item)
        elif item is not None and label == "shelf":
            books_on_shelf(c, rng, item, 1)
    if depth_left >= 0.4 and chance(rng, 0.1 if narrow < 2.2 else 0.5):
        _against_wall(c, rng, "bench", uni(rng, 0.9, 1.6), 0.4, 0.45)
    if chance(rng, style.decor["plant"] * 0.4):
        floor_plant(c, rng)
    if chance(rng, style.decor["mirror"] * 0.25):
        wall_decor(c, rng, "mirror", uni(rng, 0.4, 0.8), uni(rng, 0.8, 1.4), uni(rng, 0.5, 0.9), tuple(long_walls))
    if chance(rng, style.decor["clock"] * (0.6 if narrow >= 2.2 else 0.2)):
        clock(c, rng, tuple(long_walls))


def entryway(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style)
    area = (c.plan.x1 - c.plan.x0) * (c.plan.y1 - c.plan.y0)
    if style.public and area > 12:  # a lobby: reception counter, waiting seats
        _against_wall(c, rng, "counter", uni(rng, 1.6, 2.6), uni(rng, 0.6, 0.8), 1.05)
        if chance(rng, 0.6):
            sofa_group(c, rng, style, uni(rng, 1.6, 2.2))
        for _ in range(int(rng.integers(1, 4))):
            _against_wall(c, rng, "chair", 0.55, 0.55, 0.85)
    if chance(rng, 0.4):
        _against_wall(c, rng, "bench", uni(rng, 0.8, 1.3), uni(rng, 0.35, 0.45), 0.45)
    if chance(rng, 0.55):
        cab = _against_wall(c, rng, "cabinet", uni(rng, 0.6, 1.2), uni(rng, 0.3, 0.4), uni(rng, 0.85, 1.1))
        if cab is not None:
            if chance(rng, style.decor["mirror"] + 0.2):
                wall_decor(
                    c,
                    rng,
                    "mirror",
                    cab.w * 0.8,
                    uni(rng, 0.6, 0.9),
                    cab.h + 0.2,
                    (_wall_of(cab),),
                    cab.x if _wall_of(cab) in (0, 2) else cab.y,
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
        _against_wall(c, rng, "stool", 0.35, 0.35, 0.45)
    _decor(c, rng, style)


def office(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style)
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
            _against_wall(c, rng, "chair", 0.5, 0.5, 0.85)
    for _ in range(int(rng.integers(1, 3))):
        if chance(rng, 0.6):
            _shelf(c, rng, books=3)
    if chance(rng, 0.45):
        cab = _against_wall(c, rng, "cabinet", uni(rng, 0.45, 1.0), uni(rng, 0.45, 0.62), uni(rng, 0.7, 1.3))
        if cab is not None and chance(rng, 0.3):
            small_on(c, rng, "plant", cab)
    if chance(rng, 0.1):
        _against_wall(c, rng, "sofa", uni(rng, 1.4, 1.9), 0.85, 0.85)
    if chance(rng, style.decor["curtain"] * 0.6):
        add_curtains(c, rng)
    _decor(c, rng, style)


def meeting_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    _openings(c, rng, style)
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
        _against_wall(c, rng, "cabinet", uni(rng, 0.8, 1.6), 0.45, 0.9)
    if chance(rng, 0.3):
        _against_wall(c, rng, "counter", uni(rng, 1.0, 2.0), 0.55, 0.9)
    if table is not None and chance(rng, 0.2):
        small_on(c, rng, "vase", table)
    if chance(rng, 0.5):
        clock(c, rng)
    if chance(rng, style.decor["curtain"]):
        add_curtains(c, rng)
    _decor(c, rng, style)


def lounge(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """A staff room / break room: kitchenette, a seating group and a table with chairs."""
    _openings(c, rng, style, sill=1.0)
    if chance(rng, 0.75):
        counter_run(c, rng, style, appliances=False, min_length=1.2)
        if chance(rng, 0.8):
            _against_wall(c, rng, "refrigerator", 0.7, 0.7, 1.8)
    sofa_group(c, rng, style, uni(rng, 1.6, 2.2))
    _dining_table(c, rng, style, small=True)
    if chance(rng, 0.3):
        _shelf(c, rng, books=2)
    for _ in range(2):
        if chance(rng, style.decor["plant"]):
            floor_plant(c, rng)
    if chance(rng, 0.6):
        clock(c, rng)
    _decor(c, rng, style, 0.5)


def _front_wall(c: Canvas, style: Style) -> int:
    plan = c.plan
    walls = sorted(range(4), key=lambda w: wall_length(plan, w), reverse=not style.class_front_short)
    windows = {w for w, *_ in windows_of(c)}
    no_window = [w for w in walls if w not in windows]
    return (no_window or walls)[0] if not style.class_front_short else walls[0]


def classroom(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    """Rows of student desks with chairs facing the front wall, the teacher's desk at the front."""
    _openings(c, rng, style, per_wall=5)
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
        _against_wall(c, rng, "sink", 0.55, 0.45, 0.86)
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
    _openings(c, rng, style)
    for _ in range(int(rng.integers(3, 8))):
        shelf = _against_wall(c, rng, "shelf", uni(rng, 1.0, 2.0), uni(rng, 0.35, 0.5), uni(rng, 1.6, 2.2), "no_window")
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
    _decor(c, rng, style)


RULES: dict[str, Rule] = {
    "bedroom": bedroom, "kitchen": kitchen, "living_room": living_room, "dining_room": dining_room,
    "bathroom": bathroom, "toilet": toilet_room, "closet": closet, "laundry_room": laundry_room,
    "garage": garage, "hallway": hallway, "entryway": entryway, "office": office,
    "meeting_room": meeting_room, "lounge": lounge, "classroom": classroom, "library": library,
}  # fmt: skip
"""Room type -> furnishing rule (office and school toilets use ``public_toilet``)."""


def furnish(canvas: Canvas, rng: np.random.Generator, style: Style) -> list[Item]:
    """Furnish one room in place and return its items."""
    rule = public_toilet if style.public and canvas.plan.type == "toilet" else RULES.get(canvas.plan.type, hallway)
    rule(canvas, rng, style)
    return canvas.items
