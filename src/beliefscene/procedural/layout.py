"""Floor plans: axis-aligned rectangular rooms tiling a rectangle along a hallway spine.

A level is a *double-loaded corridor*: a hallway spine along x with a band of rooms on each side
(y below and above it). Small rooms (toilets, closets, laundry, small bathrooms) may share one slot
of a band, one behind the other; the back one opens into its neighbour (an ensuite bathroom or a
walk-in closet) or into the room in front. A hotel's guest room is one slot of three rooms: its
bathroom and its entry (a small hallway, the door from the corridor) side by side at the front, the
bedroom across the back; neighbouring guest rooms are mirrored so that their bathrooms share a wall.
Long spines are cut into several hallway rooms. Walls
are numbered 0 south (y = y_min), 1 east (x = x_max), 2 north (y = y_max), 3 west (x = x_min).
A door's position ``t`` is the world x (walls 0, 2) or y (walls 1, 3) of its centre, metres.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from beliefscene.procedural.stats import (
    AREA_QUANTILES,
    GUEST_BATH,
    HALL_SEGMENT_MAX,
    HALL_WIDTH,
    KIND_AREAS,
    MIN_WIDTH,
)

SMALL_TYPES = frozenset({"toilet", "closet", "laundry_room", "bathroom", "spa"})
SOCIAL_PAIRS = frozenset(
    {
        frozenset({"kitchen", "dining_room"}),
        frozenset({"dining_room", "living_room"}),
        frozenset({"kitchen", "living_room"}),
        frozenset({"bedroom", "bathroom"}),
        frozenset({"office", "meeting_room"}),
        frozenset({"lounge", "kitchen"}),
        frozenset({"entryway", "bar"}),
        frozenset({"bar", "dining_room"}),
    }
)
"""Neighbours in a band that often get a connecting door or an open passage."""

ZONE = {
    "entryway": 0, "living_room": 1, "dining_room": 2, "kitchen": 3, "lounge": 3, "laundry_room": 4,
    "garage": 4, "toilet": 5, "meeting_room": 5, "bathroom": 6, "bedroom": 6, "closet": 6,
    "office": 7, "classroom": 7, "library": 8, "bar": 1, "gym": 6, "spa": 8, "guest_room": 10,
}  # fmt: skip
"""Rough order of room types along the spine (plus noise): public rooms first, private ones later."""

MAX_DEPTH = {"apartment": 5.5, "house": 6.0, "office": 6.5, "school": 9.0, "hotel": 8.7, "wellness": 11.0}

GUEST_DEPTH = (6.2, 8.4)
"""Depth range (m) of a hotel band holding guest rooms: the rooms' depth with their bathrooms (``stats``)."""

NARROW_DOOR = 0.75
"""A door's width (m) where the usual one does not fit a room's front on one corridor segment."""

NARROW_DOOR_KINDS = frozenset({"hotel", "wellness"})
"""Kinds whose rooms fall back on ``NARROW_DOOR``. The older kinds do not yet: a narrow room of theirs (an
office's or a school's toilet, a house's toilet behind a wide door) can be left with no door, and fixing
that redraws every building after it (the shipped model was trained on them)."""

DEEP_SHARE = 0.3
"""In hotels and wellness centres a small room's slot is at least this share of its band's depth wide."""


@dataclass(frozen=True)
class Door:
    """An opening on a room wall: ``wall`` 0-3, centre ``t`` (m, see module doc), ``width`` (m).

    ``leaf`` False is an open passage (no door object); ``outside`` marks an exterior door.
    """

    wall: int
    t: float
    width: float
    leaf: bool = True
    outside: bool = False


@dataclass(frozen=True)
class RoomPlan:
    """One rectangular room of a floor plan (metres, z up) and its openings."""

    id: str
    type: str
    level: int
    x0: float
    y0: float
    x1: float
    y1: float
    z0: float
    height: float
    exterior: tuple[int, ...]
    doors: tuple[Door, ...]


@dataclass
class _Cell:
    """A room being laid out (mutable while the level is built)."""

    type: str
    x0: float = 0.0
    y0: float = 0.0
    x1: float = 0.0
    y1: float = 0.0
    exterior: set[int] = field(default_factory=set)
    doors: list[Door] = field(default_factory=list)


def draw_area(rng: np.random.Generator, room_type: str, scale: float = 1.0, kind: str = "") -> float:
    """A log-normal floor area (m^2) through the type's p50 and p90 (of the building ``kind``'s own where
    ``stats.KIND_AREAS`` has them), clipped to [0.7 p10, 1.2 p90]."""
    p10, p50, p90 = KIND_AREAS.get(kind, {}).get(room_type, AREA_QUANTILES[room_type])
    sigma = math.log(p90 / p50) / 1.2816
    area = float(np.exp(rng.normal(math.log(p50), sigma)))
    return scale * min(max(area, 0.7 * p10), 1.2 * p90)


def _split_bands(rng: np.random.Generator, rooms: list[tuple[str, float]]) -> list[list[tuple[str, float]]]:
    """Assign rooms to the two bands, balancing area (largest first, random ties)."""
    bands: list[list[tuple[str, float]]] = [[], []]
    totals = [0.0, 0.0]
    entry = [r for r in rooms if r[0] == "entryway"]
    rest = sorted((r for r in rooms if r[0] != "entryway"), key=lambda r: -r[1] * rng.uniform(0.85, 1.15))
    for room in entry:
        bands[0].append(room)
        totals[0] += room[1]
    for room in rest:
        side = 0 if totals[0] + rng.uniform(-2, 2) < totals[1] else 1
        bands[side].append(room)
        totals[side] += room[1]
    return bands


def _band_depth(rng: np.random.Generator, band: list[tuple[str, float]], kind: str) -> float:
    if any(t == "guest_room" for t, _ in band):
        return float(rng.uniform(*GUEST_DEPTH))
    mains = [a for t, a in band if t not in SMALL_TYPES]
    base = math.sqrt(float(np.mean(mains))) if mains else 2.6
    return float(np.clip(base * rng.uniform(0.95, 1.2), 2.6, MAX_DEPTH[kind]))


def _order(rng: np.random.Generator, band: list[tuple[str, float]]) -> list[tuple[str, float]]:
    keyed = [(ZONE.get(t, 5) + rng.uniform(0.0, 3.0) if t != "entryway" else -1.0, t, a) for t, a in band]
    return [(t, a) for _, t, a in sorted(keyed)]


def _min_width(room_type: str, kind: str, depth: float) -> float:
    """The least width (m) of a room's slot: the type's, and in the deep bands of hotels and wellness centres
    a third of the depth for small rooms (a store or a toilet room, not a 1 m by 8 m slit)."""
    deep = kind in ("hotel", "wellness") and room_type in SMALL_TYPES
    return max(MIN_WIDTH[room_type], DEEP_SHARE * depth) if deep else MIN_WIDTH[room_type]


def _slots(
    rng: np.random.Generator, band: list[tuple[str, float]], depth: float, kind: str
) -> list[tuple[float, list]]:
    """Slots of a band: (width, [(type, depth share)] front first); one or two rooms per slot."""
    slots: list[tuple[float, list]] = []
    queue = _order(rng, band)
    i = 0
    while i < len(queue):
        rtype, area = queue[i]
        minw = _min_width(rtype, kind, depth)
        narrow = rtype in SMALL_TYPES and area / depth < 1.3 * minw
        if narrow and i + 1 < len(queue) and queue[i + 1][0] in SMALL_TYPES and depth >= 2.6:
            other, area2 = queue[i + 1]
            width = max(minw, _min_width(other, kind, depth), (area + area2) / depth)
            front_share = float(np.clip(area / (area + area2), 1.2 / depth, 1 - 1.2 / depth))
            pair = [(rtype, front_share), (other, 1 - front_share)]
            if other != "closet" and rtype == "closet":
                pair = [(other, 1 - front_share), (rtype, front_share)]
            slots.append((width, pair))
            i += 2
            continue
        if narrow and depth - area / max(minw, math.sqrt(area)) >= 1.3 and rng.random() < 0.25:
            width = max(minw, math.sqrt(area))
            share = float(np.clip(area / width / depth, 1.2 / depth, 1 - 1.2 / depth))
            slots.append((width, [(rtype, share), ("closet", 1 - share)]))
        else:
            slots.append((max(minw, area / depth), [(rtype, 1.0)]))
        i += 1
    return slots


def _balance(slots: list[list[tuple[float, list]]], depths: list[float], kind: str, moves: int = 3) -> None:
    """Move single-room slots from the longer band to the shorter one while that evens their lengths."""
    for _ in range(moves):
        lengths = [sum(w for w, _ in s) for s in slots]
        long_band = 0 if lengths[0] > lengths[1] else 1
        short_band = 1 - long_band
        gap = lengths[long_band] - lengths[short_band]
        best, best_gap = -1, gap
        for i, (width, rooms) in enumerate(slots[long_band]):
            if len(rooms) != 1 or rooms[0][0] == "entryway":
                continue
            least = _min_width(rooms[0][0], kind, depths[short_band])
            new_width = max(least, width * depths[long_band] / depths[short_band])
            new_gap = abs(gap - width - new_width)
            if new_gap < best_gap - 0.3:
                best, best_gap = i, new_gap
        if best < 0:
            return
        width, rooms = slots[long_band].pop(best)
        least = _min_width(rooms[0][0], kind, depths[short_band])
        new_width = max(least, width * depths[long_band] / depths[short_band])
        slots[short_band].append((new_width, rooms))


def _filler(kind: str, width: float, depth: float) -> str:
    if kind == "hotel":
        return "guest_room" if width >= MIN_WIDTH["guest_room"] and depth >= GUEST_DEPTH[0] else "closet"
    if kind == "wellness":
        return "office" if width >= 2.4 else "closet"
    if kind == "school":
        return "classroom" if width >= 6.0 else "closet"
    if kind == "office":
        return "office"
    return "office" if width * depth >= 8.0 else "closet"


def _stretch(rng: np.random.Generator, slots: list[tuple[float, list]], length: float, kind: str, depth: float) -> None:
    """Widen (or pad with a filler room) a band's slots so they sum to ``length``."""
    extra = length - sum(w for w, _ in slots)
    if extra > (4.0 if kind in ("apartment", "house") else 2.6):
        filler = _filler(kind, extra, depth)
        position = int(rng.integers(1 if slots and slots[0][1][0][0] == "entryway" else 0, len(slots) + 1))
        slots.insert(position, (extra, [(filler, 1.0)]))
        extra = 0.0
    if extra <= 1e-9:
        return
    grow = [i for i, (_, rooms) in enumerate(slots) if len(rooms) == 1 and rooms[0][0] not in SMALL_TYPES]
    grow = grow or list(range(len(slots)))
    total = sum(slots[i][0] for i in grow)
    for i in grow:
        width, rooms = slots[i]
        slots[i] = (width + extra * width / total, rooms)


def _hall_segments(rng: np.random.Generator, length: float, kind: str) -> list[tuple[float, float]]:
    count = max(1, math.ceil(length / HALL_SEGMENT_MAX[kind]))
    cuts = np.sort(np.linspace(0, length, count + 1)[1:-1] + rng.uniform(-0.8, 0.8, count - 1))
    edges = [0.0, *[float(c) for c in cuts], length]
    return list(itertools.pairwise(edges))


def _door_t(a0: float, a1: float, b0: float, b1: float, width: float, rng: np.random.Generator) -> float | None:
    """A door centre inside the overlap of [a0, a1] and [b0, b1] with 0.1 m margins, or None."""
    lo, hi = max(a0, b0) + 0.1 + width / 2, min(a1, b1) - 0.1 - width / 2
    if hi < lo:
        return None
    # doors near a corner are more common than mid-wall
    return float(lo if rng.random() < 0.35 else hi if rng.random() < 0.3 else rng.uniform(lo, hi))


def _connect(
    rng: np.random.Generator,
    a: _Cell,
    b: _Cell,
    width: float,
    edges: list[tuple[int, int]],
    ids: tuple[int, int],
    leaf: bool = True,
) -> bool:
    """Put a door on the shared wall of a and b (if they share one long enough); record the edge."""
    eps = 1e-6
    if abs(a.y1 - b.y0) < eps or abs(a.y0 - b.y1) < eps:
        t = _door_t(a.x0, a.x1, b.x0, b.x1, width, rng)
        wall_a, wall_b = (2, 0) if abs(a.y1 - b.y0) < eps else (0, 2)
    elif abs(a.x1 - b.x0) < eps or abs(a.x0 - b.x1) < eps:
        t = _door_t(a.y0, a.y1, b.y0, b.y1, width, rng)
        wall_a, wall_b = (1, 3) if abs(a.x1 - b.x0) < eps else (3, 1)
    else:
        return False
    if t is None:
        return False
    a.doors.append(Door(wall_a, t, width, leaf))
    b.doors.append(Door(wall_b, t, width, leaf))
    edges.append(ids)
    return True


def plan_level(
    rng: np.random.Generator,
    rooms: list[tuple[str, float]],
    kind: str,
    level: int,
    z0: float,
    height: float,
    door_width: float,
    front_door: bool = True,
) -> tuple[list[_Cell], list[tuple[int, int]]]:
    """Lay out one level: cells (hallways included) and index pairs of connected cells."""
    hall_w = float(rng.uniform(*HALL_WIDTH[kind]))
    bands = _split_bands(rng, rooms)
    depths = [_band_depth(rng, band, kind) for band in bands]
    slots = [_slots(rng, band, d, kind) for band, d in zip(bands, depths, strict=True)]
    _balance(slots, depths, kind)
    length = max(sum(w for w, _ in s) for s in slots)
    length = max(length, 3.0)
    for band_slots, depth in zip(slots, depths, strict=True):
        _stretch(rng, band_slots, length, kind, depth)
    cells: list[_Cell] = []
    edges: list[tuple[int, int]] = []
    y_hall = depths[0]
    hall_ids: list[int] = []
    segments = _hall_segments(rng, length, kind)
    for k, (s0, s1) in enumerate(segments):
        cell = _Cell("hallway", s0, y_hall, s1, y_hall + hall_w)
        if k == 0:
            cell.exterior.add(3)
        if k == len(segments) - 1:
            cell.exterior.add(1)
        if k > 0:
            prev = cells[hall_ids[-1]]
            t = (y_hall + y_hall + hall_w) / 2
            prev.doors.append(Door(1, t, hall_w * 0.9, leaf=False))
            cell.doors.append(Door(3, t, hall_w * 0.9, leaf=False))
            edges.append((hall_ids[-1], len(cells)))
        hall_ids.append(len(cells))
        cells.append(cell)
    for band, (band_slots, depth) in enumerate(zip(slots, depths, strict=True)):
        x = 0.0
        full_depth: list[int] = []  # cell index of each slot's front room
        guests = 0
        for n, (width, parts) in enumerate(band_slots):
            x_end = length if n == len(band_slots) - 1 else x + width
            if parts[0][0] == "guest_room":
                sides = {3} if n == 0 else set()
                sides |= {1} if n == len(band_slots) - 1 else set()
                band_y = (y_hall, -1.0) if band == 0 else (y_hall + hall_w, 1.0)
                halls = [(h, cells[h]) for h in hall_ids]
                _guest_room(rng, cells, edges, (x, x_end), band_y, depth, sides, halls, door_width, guests % 2 == 1)
                full_depth.append(-1)
                guests += 1
                x = x_end
                continue
            offset = 0.0
            slot_cells: list[int] = []
            for rtype, share in parts:
                d = depth * share
                if band == 0:  # front (near the hall) is the top of the south band
                    y1 = y_hall - offset
                    cell = _Cell(rtype, x, y1 - d, x_end, y1)
                else:
                    y0 = y_hall + hall_w + offset
                    cell = _Cell(rtype, x, y0, x_end, y0 + d)
                offset += d
                if offset >= depth - 1e-6:
                    cell.exterior.add(0 if band == 0 else 2)
                if n == 0:
                    cell.exterior.add(3)
                if n == len(band_slots) - 1:
                    cell.exterior.add(1)
                slot_cells.append(len(cells))
                cells.append(cell)
            full_depth.append(slot_cells[0] if len(slot_cells) == 1 else -1)
            front = slot_cells[0]
            # the front room opens onto the hallway segment it overlaps most
            order = sorted(hall_ids, key=lambda h: -(min(cells[h].x1, x_end) - max(cells[h].x0, x)))
            widths = (door_width, NARROW_DOOR) if kind in NARROW_DOOR_KINDS else (door_width,)
            for width in widths:
                if any(_connect(rng, cells[front], cells[h], width, edges, (front, h)) for h in order):
                    break
            for back in slot_cells[1:]:
                neighbours = [full_depth[n - 1]] if n > 0 and full_depth[n - 1] >= 0 else []
                if cells[back].type != "bathroom" and rng.random() < 0.5:
                    neighbours = []
                done = any(
                    _connect(rng, cells[back], cells[m], door_width * 0.95, edges, (back, m))
                    for m in neighbours
                    if cells[m].type in ("bedroom", "office", "living_room", "kitchen", "laundry_room")
                )
                if not done:
                    _connect(rng, cells[back], cells[front], door_width * 0.95, edges, (back, front))
            if n > 0 and full_depth[n - 1] >= 0 and len(slot_cells) == 1:
                left, right = cells[full_depth[n - 1]], cells[front]
                if frozenset({left.type, right.type}) in SOCIAL_PAIRS and rng.random() < 0.55:
                    open_plan = left.type != "bedroom" and right.type != "bedroom" and rng.random() < 0.5
                    width = float(rng.uniform(1.0, 1.8)) if open_plan else door_width
                    _connect(rng, left, right, width, edges, (full_depth[n - 1], front), leaf=not open_plan)
            x = x_end
    if front_door:
        _add_front_door(rng, cells, hall_ids[0], door_width)
    return cells, edges


def _guest_room(
    rng: np.random.Generator,
    cells: list[_Cell],
    edges: list[tuple[int, int]],
    span: tuple[float, float],
    band_y: tuple[float, float],
    depth: float,
    sides: set[int],
    halls: list[tuple[int, _Cell]],
    door_width: float,
    mirrored: bool,
) -> None:
    """A hotel guest room in the slot ``span`` (x0, x1): bathroom and entry at the front, bedroom behind.

    ``band_y`` is (the band's edge on the corridor, +1 or -1: the direction away from it); ``sides`` the
    exterior walls (1, 3) of the slot's ends; ``halls`` (cell index, cell) of the corridor; ``mirrored``
    puts the bathroom at the slot's east end (neighbours mirror each other). Where the entry's front meets
    two corridor segments with no room for a door on either, the room is mirrored, then the door narrowed."""
    x0, x1 = span
    edge, away = band_y
    bath_w = min(float(rng.uniform(*GUEST_BATH["width"])), x1 - x0 - door_width - 0.35)
    bath_d = min(float(rng.uniform(*GUEST_BATH["depth"])), depth - 3.0)
    fy0, fy1 = min(edge, edge + away * bath_d), max(edge, edge + away * bath_d)
    by0, by1 = min(edge + away * bath_d, edge + away * depth), max(edge + away * bath_d, edge + away * depth)
    first = len(cells)
    b, e, r = first, first + 1, first + 2
    for width, east in ((door_width, mirrored), (door_width, not mirrored), (0.75, mirrored), (0.75, not mirrored)):
        split = x1 - bath_w if east else x0 + bath_w
        bath = _Cell("bathroom", split, fy0, x1, fy1) if east else _Cell("bathroom", x0, fy0, split, fy1)
        entry = _Cell("hallway", x0, fy0, split, fy1) if east else _Cell("hallway", split, fy0, x1, fy1)
        overlap = sorted(halls, key=lambda hc: -(min(hc[1].x1, entry.x1) - max(hc[1].x0, entry.x0)))
        if any(_connect(rng, entry, hall, width, edges, (e, h)) for h, hall in overlap):
            break
    bed = _Cell("bedroom", x0, by0, x1, by1, exterior={0 if away < 0 else 2} | sides)
    for cell in (bath, entry):
        if 3 in sides and cell.x0 <= x0 + 1e-9:
            cell.exterior.add(3)
        if 1 in sides and cell.x1 >= x1 - 1e-9:
            cell.exterior.add(1)
    cells += [bath, entry, bed]
    _connect(rng, bath, entry, door_width * 0.85, edges, (b, e))
    _connect(rng, entry, bed, min(1.0, entry.x1 - entry.x0 - 0.25), edges, (e, r), leaf=False)


def _add_front_door(rng: np.random.Generator, cells: list[_Cell], hall: int, door_width: float) -> None:
    """An exterior door on the entryway (when there is one) or on the west end of the hallway."""
    entry = next((c for c in cells if c.type == "entryway"), None)
    width = door_width + 0.1
    if entry is not None:
        wall = 0 if 0 in entry.exterior else 3
        lo, hi = (entry.x0, entry.x1) if wall == 0 else (entry.y0, entry.y1)
    else:
        entry, wall = cells[hall], 3
        lo, hi = entry.y0, entry.y1
    width = min(width, hi - lo - 0.2)
    t = float(rng.uniform(lo + 0.1 + width / 2, max(lo + 0.1 + width / 2, hi - 0.1 - width / 2)))
    entry.doors.append(Door(wall, t, width, True, outside=True))


def freeze(cells: list[_Cell], first: int, level: int, z0: float, height: float) -> list[RoomPlan]:
    """RoomPlans (ids ``r<first + i>``) from laid-out cells."""
    return [
        RoomPlan(
            id=f"r{first + i}",
            type=c.type,
            level=level,
            x0=round(c.x0, 4),
            y0=round(c.y0, 4),
            x1=round(c.x1, 4),
            y1=round(c.y1, 4),
            z0=z0,
            height=height,
            exterior=tuple(sorted(c.exterior)),
            doors=tuple(c.doors),
        )
        for i, c in enumerate(cells)
    ]
