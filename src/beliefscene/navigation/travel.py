"""Shortest walking distances in a building: straight lines inside a room, portals between rooms.

The graph's nodes are the portal ends. Inside a room every pair of its ends is joined by their straight
XY distance; a portal joins its two ends by its ``cost``, which already holds the metres from one end to
the other (0 for a door, whose ends share XY; the stairs' length; a passage's length). All-pairs shortest
paths between the ends are computed once, so a query from point a in room A to point b in room B is
``min over ends e of A, f of B of |a - e| + D[e, f] + |f - b|`` (XY distances), and within one room the
straight line. Heights only matter through the portals' costs: a point's z picks nothing but its level in
``room_at``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import csgraph_from_dense, shortest_path
from scipy.spatial.distance import cdist

from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.navigation.connectivity import Connectivity

__all__ = ["TravelModel"]

LEVEL_TOLERANCE_M = 0.3
"""``room_at``: a point at most this far below a level's floor is on that level."""

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]


class TravelModel:
    """Shortest walking distances (metres) in a building: straight lines inside a room, portals between rooms."""

    def __init__(self, scene: SceneGraph, connectivity: Connectivity) -> None:
        """Precompute the shortest paths between portal ends (portals naming a room the scene lacks are left out)."""
        self._ids = [room.id for room in scene.rooms]
        self._index = {room_id: k for k, room_id in enumerate(self._ids)}
        self._lo = np.array([room.bounds.min for room in scene.rooms], np.float64)  # [rooms, 3]
        self._hi = np.array([room.bounds.max for room in scene.rooms], np.float64)
        self._level = np.array([room.level for room in scene.rooms])
        self._levels = sorted({room.level for room in scene.rooms})
        self._floors = [float(np.median(self._lo[self._level == v, 2])) for v in self._levels]  # [levels] metres
        portals = [p for p in connectivity.portals if all(r in self._index for r in p.rooms) and len(set(p.rooms)) == 2]
        self._end_xyz = np.array([end for p in portals for end in p.ends], np.float64).reshape(-1, 3)  # [ends, 3]
        self._end_room = np.array([self._index[r] for p in portals for r in p.rooms], np.intp)  # [ends]
        self._room_ends = [np.flatnonzero(self._end_room == k) for k in range(len(self._ids))]
        costs = np.array([p.cost for p in portals], np.float64)
        self._dist, self._pred = self._all_pairs(costs)

    def _all_pairs(self, costs: FloatArray) -> tuple[FloatArray, NDArray[np.int32]]:
        """Shortest metres ``[ends, ends]`` between portal ends and the predecessor of each on its path."""
        ends = len(self._end_xyz)
        if ends == 0:
            return np.zeros((0, 0)), np.zeros((0, 0), np.int32)
        weight = np.full((ends, ends), np.inf)
        for members in self._room_ends:
            weight[np.ix_(members, members)] = cdist(self._end_xyz[members, :2], self._end_xyz[members, :2])
        first = np.arange(0, ends, 2)
        weight[first, first + 1] = np.minimum(weight[first, first + 1], costs)
        weight = np.minimum(weight, weight.T)
        np.fill_diagonal(weight, np.inf)
        graph = csgraph_from_dense(weight, null_value=np.inf)  # zero-cost doors stay edges
        dist, pred = shortest_path(graph, method="D", directed=False, return_predecessors=True)
        return np.asarray(dist, np.float64), np.asarray(pred, np.int32)

    def room_at(self, point: Vec3) -> str | None:
        """The room whose box holds ``point`` (the smallest if several), on the level given by its z: the highest
        level whose floor lies at most ``LEVEL_TOLERANCE_M`` above it (else the lowest)."""
        x, y, z = point
        below = [v for v, floor in zip(self._levels, self._floors, strict=True) if floor <= z + LEVEL_TOLERANCE_M]
        level = below[-1] if below else self._levels[0]
        inside = (self._level == level) & (self._lo[:, 0] <= x) & (x <= self._hi[:, 0])
        inside &= (self._lo[:, 1] <= y) & (y <= self._hi[:, 1])
        if not inside.any():
            return None
        area = np.prod(self._hi[:, :2] - self._lo[:, :2], axis=1)
        return self._ids[int(np.argmin(np.where(inside, area, np.inf)))]

    def _points(self, queries: Sequence[tuple[Vec3, str]]) -> tuple[FloatArray, IndexArray]:
        """XY ``[n, 2]`` and room index ``[n]`` of (point, room id) pairs; KeyError for an unknown room."""
        try:
            rooms = np.fromiter((self._index[room] for _, room in queries), np.intp, len(queries))
        except KeyError as error:
            raise KeyError(f"room {error.args[0]!r} is not a room of the travel model") from None
        xy = np.array([point[:2] for point, _ in queries], np.float64).reshape(-1, 2)
        return xy, rooms

    def _to_ends(self, xy: FloatArray, rooms: IndexArray) -> FloatArray:
        """Metres ``[n, ends]`` from each point to each portal end (through its own room's ends)."""
        out = np.full((len(xy), len(self._end_xyz)), np.inf)
        for room in np.unique(rooms):
            members, ends = np.flatnonzero(rooms == room), self._room_ends[room]
            if ends.size:
                leg = cdist(xy[members], self._end_xyz[ends, :2])  # [m, k]
                out[members] = (leg[:, :, None] + self._dist[ends][None]).min(axis=1)
        return out

    def distances(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> FloatArray:
        """Shortest walking metres ``[len(sources), len(targets)]`` between (point, room id) pairs; inf where
        unreachable. (Built target by target: the array is the transpose of a C-ordered one.)"""
        s_xy, s_room = self._points(sources)
        t_xy, t_room = self._points(targets)
        from_ends = np.ascontiguousarray(self._to_ends(s_xy, s_room).T)  # [ends, S] (distances are symmetric)
        out = np.full((len(t_xy), len(s_xy)), np.inf)  # [T, S]
        for room in np.unique(t_room):
            rows, ends = np.flatnonzero(t_room == room), self._room_ends[room]
            if ends.size:
                leg = cdist(t_xy[rows], self._end_xyz[ends, :2])  # [m, k]
                out[rows] = (leg[:, :, None] + from_ends[ends][None]).min(axis=1)
            same = np.flatnonzero(s_room == room)
            if same.size:
                cell = np.ix_(rows, same)
                out[cell] = np.minimum(out[cell], cdist(t_xy[rows], s_xy[same]))
        return out.T

    def path(self, a: Vec3, room_a: str, b: Vec3, room_b: str) -> list[Vec3]:
        """The shortest polyline from ``a`` to ``b`` (metres; portal ends in between, repeats dropped);
        empty when ``b`` cannot be reached."""
        (a_xy, b_xy), (ra, rb) = self._points([(a, room_a), (b, room_b)])
        starts, stops = self._room_ends[ra], self._room_ends[rb]
        best, pair = np.inf, None
        if starts.size and stops.size:
            leg_a = np.linalg.norm(self._end_xyz[starts, :2] - a_xy, axis=1)
            leg_b = np.linalg.norm(self._end_xyz[stops, :2] - b_xy, axis=1)
            total = leg_a[:, None] + self._dist[np.ix_(starts, stops)] + leg_b[None, :]
            i, j = np.unravel_index(int(np.argmin(total)), total.shape)
            best, pair = float(total[i, j]), (int(starts[i]), int(stops[j]))
        if ra == rb and float(np.linalg.norm(a_xy - b_xy)) <= best:
            return [a, b]
        if pair is None or not np.isfinite(best):
            return []
        return _dedupe([a, *self._end_path(*pair), b])

    def _end_path(self, first: int, last: int) -> list[Vec3]:
        """Portal ends (metres) along the shortest path from end ``first`` to end ``last``."""
        chain = [last]
        while chain[-1] != first:
            chain.append(int(self._pred[first, chain[-1]]))
        return [(float(x), float(y), float(z)) for x, y, z in self._end_xyz[chain[::-1]]]


def _dedupe(points: list[Vec3]) -> list[Vec3]:
    """``points`` without consecutive repeats."""
    return [p for k, p in enumerate(points) if k == 0 or p != points[k - 1]]
