"""Joining the rooms a connectivity source leaves apart, rule by rule (``join_components``, ``JOIN_RULES``).

The nearest viewpoints of a navigation graph, boxes within ``GAP_M``, a stairs room spanning two levels, the
nearest rooms of consecutive levels: each rule's guessed portals join two components of the portals so far
(a spanning forest), each rule is warned once, and every guessed portal records its rule as ``source``.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from beliefscene.core.errors import BeliefSceneWarning, listed
from beliefscene.core.labels import map_room_type
from beliefscene.core.scene import Bounds, Room, SceneGraph, Vec3
from beliefscene.io.common import adjacency_edges
from beliefscene.navigation.portals import (
    STAIRS_M_PER_RISE,
    STAIRS_RISE_M,
    Connectivity,
    Portal,
    on_floor,
    shared_point,
)

__all__ = ["GAP_M", "JOIN_RULES", "join_components"]

GAP_M = 4.0
"""Rooms whose boxes lie at most this far apart (XY, metres) may be neighbours through something the graph lacks.
Physical reasoning, not a fit to the given buildings: scene graphs drop rooms without annotated objects, mostly
corridors, closets, bathrooms and utility rooms, and walls are 0.1-0.3 m thick. On the 50 HM3D homes of
``../shared/data/hm3d-rooms`` (a source not used for evaluation) the smaller side of those rooms has a median
of 1.4-2.2 m and a 90th percentile of 2.9 m (closets), 3.1 m (bathrooms), 3.5 m (utility rooms), 3.8 m
(hallways): one missing room of that kind and its two walls fit in 4 m."""
JOIN_RULES = ("nearest-viewpoint", "nearby-boxes", "stairs-room", "nearest-level")
"""The rules that join rooms the source leaves apart, in the order they are tried (``join_components``)."""
_RULE_TEXT = {
    "nearest-viewpoint": "rooms holding no viewpoint of the navigation graph joined at its nearest viewpoints",
    "nearby-boxes": f"rooms joined where their boxes touch or lie within {GAP_M:g} m (a wall, a missing room)",
    "stairs-room": "levels joined through a stairs room spanning them",
    "nearest-level": f"levels joined at their nearest rooms (stairs guessed, {STAIRS_M_PER_RISE:g} m per metre "
    "climbed)",
}
_LEVEL_MARGIN_M = 0.3
"""A stairs room spans a level when its box reaches at least this far above that level's floor."""
_SHOWN = 4
"""Room pairs a joining warning names (then a count)."""
_NEIGHBOURS = 8
"""Nearest rooms of the next level a room is tried with by ``nearest-level`` (box centres, a KD-tree)."""

_Candidate = tuple[float, int, int, Portal]  # (metres apart, room index, room index, the portal if taken)


class _Components:
    """Union-find over room indices: which rooms a set of portals joins."""

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def find(self, k: int) -> int:
        while self.parent[k] != k:
            self.parent[k] = self.parent[self.parent[k]]
            k = self.parent[k]
        return k

    def join(self, a: int, b: int) -> bool:
        """Join the components of ``a`` and ``b``; False when they were one already."""
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[max(ra, rb)] = min(ra, rb)
        return True

    def count(self) -> int:
        return len({self.find(k) for k in range(len(self.parent))})


def join_components(scene: SceneGraph, connectivity: Connectivity) -> Connectivity:
    """``connectivity`` with the rooms it leaves apart joined, rule by rule (``JOIN_RULES``): each rule's
    candidate portals, nearest first, are taken where they join two components of the portals so far (a
    spanning forest: the fewest guesses). Each rule used is warned once. What no rule reaches stays apart."""
    rooms = list(scene.rooms)
    if len(rooms) < 2:
        return connectivity
    index = {room.id: k for k, room in enumerate(rooms)}
    parts = _Components(len(rooms))
    for portal in connectivity.portals:
        if all(r in index for r in portal.rooms):
            parts.join(index[portal.rooms[0]], index[portal.rooms[1]])
    added: list[Portal] = []
    used: list[str] = []
    floors = _level_floors(rooms)
    makers = {
        "nearest-viewpoint": lambda: _viewpoint_candidates(rooms, connectivity.viewpoints),
        "nearby-boxes": lambda: _nearby_candidates(rooms),
        "stairs-room": lambda: _stairs_room_candidates(rooms, floors),
        "nearest-level": lambda: _level_candidates(rooms, floors),
    }
    for rule in JOIN_RULES:
        if parts.count() == 1:
            break
        taken = [portal for _, a, b, portal in sorted(makers[rule](), key=lambda c: c[:3]) if parts.join(a, b)]
        if taken:
            added.extend(taken)
            used.append(rule)
            pairs = listed(["-".join(p.rooms) for p in taken], _SHOWN)
            count = f"{len(taken)} portal{'s' if len(taken) != 1 else ''}"
            message = f"scene {scene.id}: {count} guessed, {_RULE_TEXT[rule]}: {pairs}"
            warnings.warn(message, BeliefSceneWarning, 3)
    if not added:
        return connectivity
    return replace(connectivity, portals=(*connectivity.portals, *added), rules=(*connectivity.rules, *used))


def _level_floors(rooms: Sequence[Room]) -> dict[int, float]:
    """Each level's floor height (metres): the median of its rooms' box bottoms."""
    heights: dict[int, list[float]] = {}
    for room in rooms:
        heights.setdefault(room.level, []).append(room.bounds.min[2])
    return {level: float(np.median(values)) for level, values in heights.items()}


def _box_gap(a: Bounds, b: Bounds) -> float:
    """XY distance (metres) between two boxes; 0 where they touch or overlap."""
    gx = max(a.min[0] - b.max[0], b.min[0] - a.max[0], 0.0)
    gy = max(a.min[1] - b.max[1], b.min[1] - a.max[1], 0.0)
    return math.hypot(gx, gy)


def _clamped(xy: tuple[float, float], box: Bounds) -> tuple[float, float]:
    """``xy`` moved into ``box`` (XY)."""
    return (min(max(xy[0], box.min[0]), box.max[0]), min(max(xy[1], box.min[1]), box.max[1]))


def _gap_portal(a: Room, b: Room, rule: str, climb: float = 0.0) -> Portal:
    """A guessed portal across the gap between two boxes: each end the point of its box nearest the middle of
    the gap (``shared_point``), on its floor; cost the walk across the gap plus ``climb`` metres of stairs."""
    middle = shared_point(a.bounds, b.bounds)
    (xa, ya), (xb, yb) = _clamped(middle, a.bounds), _clamped(middle, b.bounds)
    across = math.hypot(xa - xb, ya - yb)
    kind = "stairs" if climb > 0 else "passage"
    ends = ((xa, ya, a.bounds.min[2]), (xb, yb, b.bounds.min[2]))
    return Portal((a.id, b.id), ends, kind, across + climb, rule)


def _nearby_candidates(rooms: Sequence[Room]) -> list[_Candidate]:
    """Rooms of one level whose boxes lie within ``GAP_M`` along a stretch of wall (``adjacency_edges``)."""
    index = {room.id: k for k, room in enumerate(rooms)}
    out = []
    for a_id, b_id in adjacency_edges(rooms, gap=GAP_M):
        a, b = rooms[index[a_id]], rooms[index[b_id]]
        out.append((_box_gap(a.bounds, b.bounds), index[a_id], index[b_id], _gap_portal(a, b, "nearby-boxes")))
    return out


def _viewpoint_candidates(rooms: Sequence[Room], viewpoints: Sequence[tuple[str, Vec3]]) -> list[_Candidate]:
    """Each room holding no viewpoint, to the viewpoints of other rooms within ``GAP_M`` of its box (at its
    height): a passage from the box's point nearest the viewpoint to the viewpoint."""
    index = {room.id: k for k, room in enumerate(rooms)}
    points = [(index[r], p) for r, p in viewpoints if r in index]
    if not points:
        return []
    holding = {k for k, _ in points}
    owner = np.array([k for k, _ in points], np.intp)
    xyz = np.array([p for _, p in points], np.float64)  # [V, 3]
    out = []
    for k, room in enumerate(rooms):
        if k in holding:
            continue
        low, high = np.asarray(room.bounds.min), np.asarray(room.bounds.max)
        inside = np.clip(xyz[:, :2], low[:2], high[:2])  # [V, 2]
        gap = np.linalg.norm(xyz[:, :2] - inside, axis=1)
        level = (xyz[:, 2] >= low[2] - STAIRS_RISE_M) & (xyz[:, 2] <= high[2] + STAIRS_RISE_M)
        for v in np.flatnonzero(level & (gap <= GAP_M)):
            other = rooms[int(owner[v])]
            ends = ((float(inside[v, 0]), float(inside[v, 1]), room.bounds.min[2]), on_floor(xyz[v], other))
            portal = Portal((room.id, other.id), ends, "passage", float(gap[v]), "nearest-viewpoint")
            out.append((float(gap[v]), k, int(owner[v]), portal))
    return out


def _stairs_room_candidates(rooms: Sequence[Room], floors: dict[int, float]) -> list[_Candidate]:
    """A stairs room (type ``stairs``/``staircase``) whose box reaches above another level's floor, to the rooms
    of that level within ``GAP_M`` of it (XY), climbing ``STAIRS_M_PER_RISE`` metres per metre."""
    out = []
    for k, stairs in enumerate(rooms):
        if map_room_type(stairs.type) != "stairs":
            continue
        bottom, top = stairs.bounds.min[2], stairs.bounds.max[2]
        spanned = {v for v, z in floors.items() if v != stairs.level and bottom < z <= top - _LEVEL_MARGIN_M}
        for j, room in enumerate(rooms):
            if room.level in spanned and (gap := _box_gap(stairs.bounds, room.bounds)) <= GAP_M:
                climb = STAIRS_M_PER_RISE * abs(room.bounds.min[2] - stairs.bounds.min[2])
                out.append((gap, k, j, _gap_portal(stairs, room, "stairs-room", climb)))
    return out


def _level_candidates(rooms: Sequence[Room], floors: dict[int, float]) -> list[_Candidate]:
    """The rooms of each two consecutive levels (by floor height) nearest each other in XY (each room with its
    ``_NEIGHBOURS`` nearest box centres of the other level), within ``GAP_M`` (a flight of stairs rises inside
    the building's footprint), climbing ``STAIRS_M_PER_RISE`` metres per metre."""
    levels = sorted(floors, key=floors.__getitem__)
    centre = np.array([[(r.bounds.min[i] + r.bounds.max[i]) / 2 for i in (0, 1)] for r in rooms], np.float64)
    members = {v: np.flatnonzero([r.level == v for r in rooms]) for v in levels}
    out = []
    for lower, upper in itertools.pairwise(levels):
        climb = STAIRS_M_PER_RISE * abs(floors[upper] - floors[lower])
        for here, there in ((members[lower], members[upper]), (members[upper], members[lower])):
            tree = cKDTree(centre[there])
            _, near = tree.query(centre[here], k=min(_NEIGHBOURS, len(there)))
            for k, row in zip(here, np.asarray(near).reshape(len(here), -1), strict=True):
                for j in there[row]:
                    a, b = rooms[int(k)], rooms[int(j)]
                    if (gap := _box_gap(a.bounds, b.bounds)) <= GAP_M:
                        out.append((gap, int(k), int(j), _gap_portal(a, b, "nearest-level", climb)))
    return out
