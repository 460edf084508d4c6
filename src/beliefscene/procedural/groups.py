"""Furniture groups placed as one unit: bed with nightstands, table with chairs, desk with chair,
sofa facing a tv, and a kitchen counter run (refrigerator at an end, stove apart from it)."""

from __future__ import annotations

import math

import numpy as np

from beliefscene.procedural.openings import chance, lamp_on, small_on, uni
from beliefscene.procedural.placement import (
    Canvas,
    Item,
    Rect,
    add_floor,
    add_on,
    add_wall_item,
    corner_centres,
    facing_yaw,
    is_free,
    opposite,
    try_wall,
    wall_blocked,
    wall_length,
    wall_rect,
    wall_span,
    walls_by,
)
from beliefscene.procedural.style import Style

CHAIR_W = 0.46


def _along(wall: int, r: Rect) -> tuple[float, float]:
    """The extent of ``r`` along ``wall``'s axis."""
    return (r[0], r[2]) if wall in (0, 2) else (r[1], r[3])


def bed_group(canvas: Canvas, rng: np.random.Generator, style: Style, width: float) -> Item | None:
    """A bed with its head on a wall and one or two nightstands right beside the head."""
    plan = canvas.plan
    length = uni(rng, 1.95, 2.15)
    ns_w, ns_d, ns_h = uni(rng, 0.4, 0.55), uni(rng, 0.35, 0.45), uni(rng, 0.45, 0.62)
    gap = uni(rng, 0.02, 0.12)
    counts = (2, 1) if style.two_nightstands and width >= 1.3 else (1,)
    for bed_w in (width, 1.2, 0.9):
        if bed_w > width:
            continue
        for wall in walls_by(canvas, rng, style.bed_rule):
            for n in counts:
                group = bed_w + n * (ns_w + gap)
                lo, hi = wall_span(plan, wall)
                mid = (lo + hi) / 2 + uni(rng, -0.3, 0.3)
                prefer = (mid,) if bed_w >= 1.3 else (*corner_centres(canvas, wall, group), mid)
                r = try_wall(canvas, rng, wall, group, length, 0.7, 0.15, 6, prefer)
                if r is None:
                    continue
                a, _ = _along(wall, r)
                left = n == 2 or (n == 1 and chance(rng, 0.5) and bed_w >= 1.3)
                if bed_w < 1.3 and n == 1:  # a single bed in a corner: the nightstand on the open side
                    left = abs(a - lo) > abs(_along(wall, r)[1] - hi)
                t = a
                parts: list[tuple[str, float]] = []
                if left:
                    parts.append(("nightstand", ns_w))
                parts.append(("bed", bed_w))
                if n == 2 or not left:
                    parts.append(("nightstand", ns_w))
                bed: Item | None = None
                stands: list[Item] = []
                for label, w in parts:
                    depth = length if label == "bed" else ns_d
                    h = uni(rng, 0.5, 0.62) if label == "bed" else ns_h
                    item = add_floor(canvas, label, wall_rect(plan, wall, t + w / 2, w, depth), h, facing_yaw(wall))
                    if label == "bed":
                        bed = item
                    else:
                        stands.append(item)
                    t += w + gap
                _bed_extras(canvas, rng, style, wall, bed, stands)
                return bed
    return None


def _bed_extras(
    canvas: Canvas, rng: np.random.Generator, style: Style, wall: int, bed: Item | None, stands: list[Item]
) -> None:
    for k, stand in enumerate(stands):
        if chance(rng, 0.85):
            lamp_on(canvas, rng, stand)
        elif chance(rng, 0.4):
            small_on(canvas, rng, "clock", stand)
        if k == 0 and chance(rng, 0.3):
            small_on(canvas, rng, "book", stand)
    if bed is None or not chance(rng, style.decor["cushion"] + 0.2):
        return
    count = int(rng.integers(1, 4 if bed.w >= 1.3 else 2))
    cw = min(uni(rng, 0.45, 0.6), bed.w / count - 0.02)
    ux, uy = -math.sin(bed.yaw), math.cos(bed.yaw)  # front (foot) direction
    vx, vy = math.cos(bed.yaw), math.sin(bed.yaw)  # along the head
    for k in range(count):
        along = (k + 0.5) * bed.w / count - bed.w / 2
        back = -bed.d / 2 + 0.25
        x, y = bed.x + along * vx + back * ux, bed.y + along * vy + back * uy
        add_on(canvas, "cushion", x, y, bed.z + bed.h / 2, (cw, uni(rng, 0.12, 0.2), uni(rng, 0.3, 0.45)), bed.yaw)


def chairs_around(
    canvas: Canvas,
    table: Rect,
    chair_d: float,
    per_long_side: int,
    ends: bool,
    gap: float = 0.05,
    long_x: bool = True,
) -> list[tuple[Rect, float]]:
    """Chair boxes and yaws around a table box, facing it (unchecked)."""
    x0, y0, x1, y1 = table
    out: list[tuple[Rect, float]] = []
    cw = CHAIR_W
    if long_x:
        for k in range(per_long_side):
            cx = x0 + (k + 0.5) * (x1 - x0) / per_long_side
            out.append(((cx - cw / 2, y0 - gap - chair_d, cx + cw / 2, y0 - gap), 0.0))
            out.append(((cx - cw / 2, y1 + gap, cx + cw / 2, y1 + gap + chair_d), math.pi))
        if ends:
            cy = (y0 + y1) / 2
            out.append(((x0 - gap - chair_d, cy - cw / 2, x0 - gap, cy + cw / 2), 3 * math.pi / 2))
            out.append(((x1 + gap, cy - cw / 2, x1 + gap + chair_d, cy + cw / 2), math.pi / 2))
    else:
        for k in range(per_long_side):
            cy = y0 + (k + 0.5) * (y1 - y0) / per_long_side
            out.append(((x0 - gap - chair_d, cy - cw / 2, x0 - gap, cy + cw / 2), 3 * math.pi / 2))
            out.append(((x1 + gap, cy - cw / 2, x1 + gap + chair_d, cy + cw / 2), math.pi / 2))
        if ends:
            cx = (x0 + x1) / 2
            out.append(((cx - cw / 2, y0 - gap - chair_d, cx + cw / 2, y0 - gap), 0.0))
            out.append(((cx - cw / 2, y1 + gap, cx + cw / 2, y1 + gap + chair_d), math.pi))
    return out


def table_group(
    canvas: Canvas,
    rng: np.random.Generator,
    style: Style,
    label: str,
    length: float,
    depth: float,
    height: float,
    clearance: float = 0.3,
    ends: bool = True,
    tries: int = 10,
    chair_label: str = "chair",
    centre: bool = True,
) -> Item | None:
    """A table (long side along the room's long axis) with chairs around it, in free floor space."""
    plan = canvas.plan
    long_x = (plan.x1 - plan.x0) >= (plan.y1 - plan.y0)
    per_side = max(1, int(length / 0.62))
    cd = style.chair_depth if chair_label == "chair" else 0.4
    cx, cy = (plan.x0 + plan.x1) / 2, (plan.y0 + plan.y1) / 2
    for attempt in range(tries):
        if attempt == 0 and centre:
            x, y = cx + uni(rng, -0.2, 0.2), cy + uni(rng, -0.2, 0.2)
        else:
            x, y = uni(rng, plan.x0, plan.x1), uni(rng, plan.y0, plan.y1)
        dx, dy = (length, depth) if long_x else (depth, length)
        table = (x - dx / 2, y - dy / 2, x + dx / 2, y + dy / 2)
        use_ends = ends and attempt < tries // 2
        chairs = chairs_around(canvas, table, cd, per_side, use_ends, 0.05, long_x)
        if not is_free(canvas, table, clearance):
            continue
        kept = [(r, yaw) for r, yaw in chairs if is_free(canvas, r, 0.15)]
        if len(kept) < max(2, len(chairs) // 2):
            continue
        item = add_floor(canvas, label, table, height, 0.0 if long_x else math.pi / 2)
        for r, yaw in kept:
            add_floor(canvas, chair_label, r, uni(rng, 0.8, 0.95) if chair_label == "chair" else 0.65, yaw)
        return item
    return None


def desk_with_chair(
    canvas: Canvas,
    rng: np.random.Generator,
    style: Style,
    walls: list[int],
    width: float | None = None,
    label: str = "desk",
) -> Item | None:
    """A desk against a wall with a chair in front of it facing the wall."""
    plan = canvas.plan
    w = (width or style.desk_width) * uni(rng, 0.95, 1.05)
    d = style.desk_depth
    cd = style.chair_depth
    for wall in walls:
        r = try_wall(canvas, rng, wall, w, d + cd + 0.1, 0.76, 0.1, 6)
        if r is None:
            continue
        a, b = _along(wall, r)
        t = (a + b) / 2
        desk = add_floor(canvas, label, wall_rect(plan, wall, t, w, d), uni(rng, 0.72, 0.78), facing_yaw(wall))
        ct = t + uni(rng, -0.15, 0.15) * (w - CHAIR_W)
        chair = wall_rect(plan, wall, ct, CHAIR_W + 0.04, cd, d + 0.08)
        add_floor(canvas, "chair", chair, uni(rng, 0.8, 0.95), facing_yaw(opposite(wall)))
        return desk
    return None


def sofa_group(canvas: Canvas, rng: np.random.Generator, style: Style, length: float | None = None) -> Item | None:
    """A sofa against a wall facing a tv on the opposite wall, a coffee table between, armchairs, lamp."""
    plan = canvas.plan
    sofa_w = (length or style.sofa_len) * style.scale
    sofa_d = uni(rng, 0.85, 0.98)
    for wall in walls_by(canvas, rng, "far_from_door"):
        if wall_length(canvas.plan, wall) < sofa_w + 0.3:
            continue
        lo, hi = wall_span(plan, wall)
        r = try_wall(canvas, rng, wall, sofa_w, sofa_d, 0.85, 0.15, 6, ((lo + hi) / 2 + uni(rng, -0.3, 0.3),))
        if r is None:
            continue
        a, b = _along(wall, r)
        t = (a + b) / 2
        sofa = add_floor(canvas, "sofa", r, uni(rng, 0.8, 0.92), facing_yaw(wall))
        _tv_opposite(canvas, rng, style, opposite(wall), t)
        table = _coffee_table(canvas, rng, wall, t, sofa_d)
        if table is not None:
            _armchairs(canvas, rng, style, wall, table)
        _sofa_lamp(canvas, rng, wall, a, b)
        _sofa_cushions(canvas, rng, style, sofa)
        return sofa
    return None


def _tv_opposite(canvas: Canvas, rng: np.random.Generator, style: Style, wall: int, t: float) -> None:
    plan = canvas.plan
    tv_w = uni(rng, 0.9, 1.5)
    stand_w = max(tv_w + 0.1, uni(rng, 1.2, 1.8))
    stand = None
    if not style.tv_on_wall or chance(rng, 0.5):
        r = try_wall(canvas, rng, wall, stand_w, uni(rng, 0.38, 0.48), 0.55, 0.1, 6, (t, t - 0.4, t + 0.4))
        if r is not None:
            stand = add_floor(canvas, "cabinet", r, uni(rng, 0.42, 0.6), facing_yaw(wall))
    if stand is not None and not style.tv_on_wall:
        add_on(
            canvas, "tv", stand.x, stand.y, stand.z + stand.h / 2, (tv_w, uni(rng, 0.08, 0.2), tv_w * 0.58), stand.yaw
        )
        return
    t_tv = t if stand is None else (stand.x if wall in (0, 2) else stand.y)
    lo, hi = wall_span(plan, wall)
    t_tv = min(max(t_tv, lo + tv_w / 2 + 0.05), hi - tv_w / 2 - 0.05)
    z0 = uni(rng, 0.95, 1.2)
    if not wall_blocked(canvas, wall, t_tv - tv_w / 2, t_tv + tv_w / 2, z0, z0 + tv_w * 0.58) and hi - lo > tv_w + 0.1:
        add_wall_item(canvas, "tv", wall, t_tv, tv_w, 0.08, z0, tv_w * 0.58)
    elif stand is not None:  # the wall is taken (a window or door above the stand): stand the tv on it
        add_on(
            canvas, "tv", stand.x, stand.y, stand.z + stand.h / 2, (tv_w, uni(rng, 0.08, 0.2), tv_w * 0.58), stand.yaw
        )


def _coffee_table(canvas: Canvas, rng: np.random.Generator, wall: int, t: float, sofa_d: float) -> Item | None:
    w, d = uni(rng, 0.8, 1.3), uni(rng, 0.5, 0.75)
    r = wall_rect(canvas.plan, wall, t, w, d, sofa_d + uni(rng, 0.35, 0.5))
    if not is_free(canvas, r, 0.3):
        return None
    table = add_floor(canvas, "table", r, uni(rng, 0.38, 0.48), facing_yaw(wall))
    if chance(rng, 0.45):
        small_on(canvas, rng, "vase", table)
    elif chance(rng, 0.3):
        small_on(canvas, rng, "book", table)
    return table


def _armchairs(canvas: Canvas, rng: np.random.Generator, style: Style, wall: int, table: Item) -> None:
    s = uni(rng, 0.7, 0.85)
    gap = uni(rng, 0.3, 0.45)
    along_x = wall in (0, 2)
    tw = table.w
    for side in rng.permutation(2).tolist()[: style.armchairs]:
        sign = -1.0 if side == 0 else 1.0
        if along_x:
            cx = table.x + sign * (tw / 2 + gap + s / 2)
            r = (cx - s / 2, table.y - s / 2, cx + s / 2, table.y + s / 2)
            yaw = 3 * math.pi / 2 if sign < 0 else math.pi / 2
        else:
            cy = table.y + sign * (tw / 2 + gap + s / 2)
            r = (table.x - s / 2, cy - s / 2, table.x + s / 2, cy + s / 2)
            yaw = 0.0 if sign < 0 else math.pi
        if is_free(canvas, r, 0.15):
            add_floor(canvas, "chair", r, uni(rng, 0.8, 0.95), yaw)


def _sofa_lamp(canvas: Canvas, rng: np.random.Generator, wall: int, a: float, b: float) -> None:
    plan = canvas.plan
    side_table = chance(rng, 0.5)
    s = uni(rng, 0.4, 0.55) if side_table else uni(rng, 0.3, 0.4)
    for t in rng.permutation([a - 0.08 - s / 2, b + 0.08 + s / 2]).tolist():
        lo, hi = wall_span(plan, wall)
        if t - s / 2 < lo or t + s / 2 > hi:
            continue
        r = wall_rect(plan, wall, t, s, s, 0.05)
        if not is_free(canvas, r, 0.05):
            continue
        if side_table:
            base = add_floor(canvas, "table", r, uni(rng, 0.5, 0.62), facing_yaw(wall))
            lamp_on(canvas, rng, base)
        else:
            add_floor(canvas, "lamp", r, uni(rng, 1.4, 1.75), 0.0)
        return


def _sofa_cushions(canvas: Canvas, rng: np.random.Generator, style: Style, sofa: Item) -> None:
    if not chance(rng, style.decor["cushion"] + 0.25):
        return
    count = int(rng.integers(2, 5))
    ux, uy = -math.sin(sofa.yaw), math.cos(sofa.yaw)
    vx, vy = math.cos(sofa.yaw), math.sin(sofa.yaw)
    for k in range(count):
        along = (k + 0.5) * sofa.w / count - sofa.w / 2 + uni(rng, -0.05, 0.05)
        back = -sofa.d / 2 + 0.22
        x, y = sofa.x + along * vx + back * ux, sofa.y + along * vy + back * uy
        size = (min(uni(rng, 0.4, 0.5), sofa.w / count - 0.02), uni(rng, 0.12, 0.2), uni(rng, 0.35, 0.45))
        add_on(canvas, "cushion", x, y, sofa.z - sofa.h / 2 + 0.42, size, sofa.yaw)


def _free_run(canvas: Canvas, wall: int, depth: float, height: float, step: float = 0.05) -> tuple[float, float]:
    """The longest free stretch (t0, t1) along ``wall`` for a run of ``depth`` m deep, ``height`` m tall."""
    lo, hi = wall_span(canvas.plan, wall)
    n = int((hi - lo) / step)
    best, start, run = (lo, lo), None, (lo, lo)
    for k in range(n):
        t0 = lo + k * step
        r = wall_rect(canvas.plan, wall, t0 + step / 2, step, depth)
        ok = is_free(canvas, r, 0.0) and not wall_blocked(canvas, wall, t0, t0 + step, 0.0, height)
        if ok and start is None:
            start = t0
        if ok and start is not None:
            run = (start, t0 + step)
            if run[1] - run[0] > best[1] - best[0]:
                best = run
        if not ok:
            start = None
    return best


def counter_run(
    canvas: Canvas, rng: np.random.Generator, style: Style, appliances: bool = True, min_length: float = 1.6
) -> tuple[list[Item], Item | None, Item | None]:
    """Counters, oven+stove and sink along one wall, refrigerator at a run end.

    Returns (counters, stove, refrigerator); the stove is at least one counter (>= 0.45 m) away
    from the refrigerator. The sink sits on a counter, under the window when the wall has one.
    """
    plan = canvas.plan
    depth = uni(rng, 0.6, 0.66)
    rule = "window" if chance(rng, 0.7) else "longest"
    counters: list[Item] = []
    stove: Item | None = None
    fridge: Item | None = None
    for wall in walls_by(canvas, rng, rule):
        t0, t1 = _free_run(canvas, wall, depth, 0.92)
        if t1 - t0 < min_length:
            continue
        if t1 - t0 > 4.2:  # a run rarely fills a long wall: keep one end (a corner) and cut it
            keep = uni(rng, 2.6, 4.2)
            t0, t1 = (t0, t0 + keep) if chance(rng, 0.5) else (t1 - keep, t1)
        yaw = facing_yaw(wall)
        fw = uni(rng, 0.7, 0.9)
        modules: list[tuple[str, float]] = []
        length = t1 - t0
        if appliances:
            stove_w = 0.6 if style.oven_under_stove else 0.76
            use_fridge = length >= fw + 0.45 + stove_w + 0.6
            rest = length - (fw if use_fridge else 0.0) - stove_w
            a = min(uni(rng, 0.45, 1.2), rest - 0.6) if rest >= 1.05 else rest / 2
            modules = [("counter", a), ("range", stove_w), ("counter", rest - a)]
            if use_fridge:
                modules.insert(0, ("refrigerator", fw))
            if not style.fridge_first:
                modules.reverse()
        else:
            modules = [("counter", length * uni(rng, 0.6, 1.0))]
        t = t0
        window_spans = [(a, b) for w, a, b, *_rest, lab in canvas.wall_items if w == wall and lab == "window"]
        for label, w in modules:
            if w < 0.3:
                t += max(w, 0.0)
                continue
            r = wall_rect(plan, wall, t + w / 2, w, depth if label != "refrigerator" else uni(rng, 0.65, 0.75))
            tall = label == "refrigerator"
            if tall and (wall_blocked(canvas, wall, t, t + w, 0.0, 1.85) or not is_free(canvas, r, 0.0)):
                t += w
                continue
            if label == "refrigerator":
                fridge = add_floor(canvas, "refrigerator", r, uni(rng, 1.7, 1.9), yaw)
            elif label == "range":
                if style.oven_under_stove:
                    oven = add_floor(canvas, "oven", r, 0.88, yaw)
                    stove = add_on(canvas, "stove", oven.x, oven.y, oven.z + oven.h / 2, (w, depth * 0.9, 0.05), yaw)
                else:
                    stove = add_floor(canvas, "stove", r, 0.92, yaw)
            else:
                counters.append(add_floor(canvas, "counter", r, uni(rng, 0.88, 0.93), yaw))
            t += w
        _sink_and_cabinets(canvas, rng, style, wall, counters, window_spans, stove)
        return counters, stove, fridge
    return counters, stove, fridge


def _sink_and_cabinets(
    canvas: Canvas,
    rng: np.random.Generator,
    style: Style,
    wall: int,
    counters: list[Item],
    window_spans: list[tuple[float, float]],
    stove: Item | None,
) -> None:
    plan = canvas.plan
    usable = [c for c in counters if c.w >= 0.6]
    if not usable:
        return
    axis = 0 if wall in (0, 2) else 1

    def centre(c: Item) -> float:
        return c.x if axis == 0 else c.y

    host = max(usable, key=lambda c: c.w)
    sink_t = centre(host) + uni(rng, -0.2, 0.2) * (host.w - 0.6)
    for a, b in window_spans:
        for c in usable:
            if centre(c) - c.w / 2 < (a + b) / 2 < centre(c) + c.w / 2:
                host, sink_t = c, min(max((a + b) / 2, centre(c) - c.w / 2 + 0.3), centre(c) + c.w / 2 - 0.3)
    sw = min(uni(rng, 0.5, 0.8), host.w - 0.1)
    sd = uni(rng, 0.4, 0.48)
    r = wall_rect(plan, wall, sink_t, sw, sd, 0.08)
    top = host.z + host.h / 2
    add_on(canvas, "sink", (r[0] + r[2]) / 2, (r[1] + r[3]) / 2, top - 0.17, (sw, sd, 0.2), host.yaw)
    if chance(rng, style.decor["towel"] * 0.5):
        lo, hi = centre(host) - host.w / 2 + 0.15, centre(host) + host.w / 2 - 0.15
        front = wall_rect(plan, wall, min(max(sink_t + sw / 2 + 0.2, lo), hi), 0.3, 0.03, host.d - 0.03)
        add_on(
            canvas,
            "towel",
            (front[0] + front[2]) / 2,
            (front[1] + front[3]) / 2,
            top - 0.45,
            (0.3, 0.03, 0.4),
            host.yaw,
        )
    others = [c for c in counters if c is not host and c.w >= 0.5]
    if style.microwave_on_counter and others:
        small_on(canvas, rng, "microwave", others[int(rng.integers(len(others)))])
    elif stove is not None and chance(rng, 0.7):
        t = centre(stove)
        if not wall_blocked(canvas, wall, t - 0.38, t + 0.38, 1.45, 1.85):
            add_wall_item(canvas, "microwave", wall, t, 0.76, 0.38, 1.5, 0.42)
    if style.wall_cabinets:
        for c in counters:
            t = centre(c)
            if c.w >= 0.45 and not wall_blocked(canvas, wall, t - c.w / 2, t + c.w / 2, 1.4, 2.1):
                add_wall_item(canvas, "cabinet", wall, t, c.w, 0.34, 1.45, min(0.72, plan.height - 1.5))
