"""Rules of the washrooms: bathroom, toilet room and the public toilets of buildings that are not homes."""

from __future__ import annotations

import numpy as np

from beliefscene.procedural.openings import (
    add_curtains,
    chance,
    floor_plant,
    picture,
    uni,
    wall_decor,
    windows_of,
)
from beliefscene.procedural.placement import (
    Canvas,
    Item,
    add_floor,
    add_on,
    corner_centres,
    facing_yaw,
    is_free,
    try_wall,
    wall_rect,
    wall_span,
    walls_by,
)
from beliefscene.procedural.rules.pieces import (
    against_wall,
    doors_and_windows,
    restore,
    snapshot,
)
from beliefscene.procedural.style import Style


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
    doors_and_windows(c, rng, style, sill=uni(rng, 1.2, 1.5), width=uni(rng, 0.5, 0.9), height=uni(rng, 0.6, 0.9))
    snap = snapshot(c)
    for attempt in range(4):
        if attempt < 2:
            _bath_and_shower(c, rng, style)
        toilet = _toilet(c, rng, 0.2 if attempt < 3 else 0.05)
        sink = _sink(c, rng, style, style.vanity and attempt < 2)
        if toilet is not None and sink is not None:
            break
        restore(c, snap)
        if attempt == 2:  # door keep-outs are what is left to give up
            c.keepout = []
    if chance(rng, 0.3):
        against_wall(c, rng, "cabinet", uni(rng, 0.35, 0.6), uni(rng, 0.3, 0.4), uni(rng, 0.8, 1.9), "no_window")
    if chance(rng, 0.12):
        against_wall(c, rng, "shelf", uni(rng, 0.4, 0.7), uni(rng, 0.25, 0.35), uni(rng, 1.0, 1.8), "no_window")
    if chance(rng, 0.1):
        against_wall(c, rng, "stool", 0.35, 0.35, 0.45)
    if chance(rng, style.decor["plant"] * 0.35):
        floor_plant(c, rng)
    if chance(rng, style.decor["picture"] * 0.3):
        picture(c, rng)
    if windows_of(c) and chance(rng, style.decor["curtain"] * 0.3):
        add_curtains(c, rng)


def toilet_room(c: Canvas, rng: np.random.Generator, style: Style) -> None:
    doors_and_windows(c, rng, style, sill=uni(rng, 1.3, 1.6), width=uni(rng, 0.4, 0.7), height=uni(rng, 0.5, 0.8))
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


def public_toilet(c: Canvas, rng: np.random.Generator, style: Style, most: int = 12) -> None:
    """Public toilets: a row of up to ``most`` toilets on one wall, sinks with mirrors on another."""
    doors_and_windows(c, rng, style, sill=uni(rng, 1.5, 1.8), width=uni(rng, 0.6, 1.0), height=0.6)
    walls = walls_by(c, rng, "far_from_door")
    stall = uni(rng, 0.85, 1.0)
    placed = 0
    for wall in walls[:2]:
        lo, hi = wall_span(c.plan, wall)
        for k in range(int((hi - lo - 0.2) / stall)):
            t = lo + 0.1 + (k + 0.5) * stall
            r = wall_rect(c.plan, wall, t, 0.42, 0.68)
            if placed < most and is_free(c, r, 0.1):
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
