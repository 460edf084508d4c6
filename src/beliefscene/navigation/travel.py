"""Shortest walking distances in a building: straight lines inside a room, portals between rooms.

The graph's nodes are the portal ends. Inside a room every pair of its ends is joined by their straight
XY distance; a portal joins its two ends by its ``cost``, which already holds the metres from one end to
the other (0 for a door, whose ends share XY; the stairs' length; a passage's length), and never less than
the straight XY line between them. So within one room the straight line is the shortest walk, and a query
from point a in room A to point b in room B is ``min over ends e of A, f of B of |a - e| + D(e, f) + |f - b|``
(XY distances). The graph is sparse (SciPy ``csgraph``); each query runs Dijkstra from the points it asks
about (a virtual node per point, joined to its room's ends), in chunks of bounded memory, so nothing grows
with the square of the number of ends. Heights only matter through the portals' costs: a point's z picks
nothing but its level in ``room_at``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.navigation.portals import Connectivity, Portal

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

__all__ = ["LEVEL_TOLERANCE_M", "TravelModel"]

LEVEL_TOLERANCE_M = 0.3
"""``room_at``: a point at most this far below a level's floor is on that level."""
CHUNK_ELEMENTS = 1 << 22
"""Distances are computed in chunks of about this many entries (32 MB of float64)."""
LEG_REACH = (2.0, 8.0)
"""``legs`` first searches within ``2 x`` the straight line ``+ 8`` metres of each source, on the ends that near
(every edge is at least its ends' XY distance, so no shorter walk leaves them), then without bound."""

LEG_CHUNK = 16
"""``legs`` runs Dijkstra from at most this many sources at a time (each chunk searches as far as its longest)."""
LEG_SCALE_M = 4.0
"""``legs`` chunks legs of one length class (straight line in [2^k, 2^(k+1)) x this) together."""

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]


class TravelModel:
    """Shortest walking distances (metres) in a building: straight lines inside a room, portals between rooms."""

    def __init__(self, scene: SceneGraph, connectivity: Connectivity) -> None:
        """The sparse graph of portal ends (portals naming a room the scene lacks are left out)."""
        self._ids = [room.id for room in scene.rooms]
        self._index = {room_id: k for k, room_id in enumerate(self._ids)}
        self._lo = np.array([room.bounds.min for room in scene.rooms], np.float64).reshape(-1, 3)  # [rooms, 3]
        self._hi = np.array([room.bounds.max for room in scene.rooms], np.float64).reshape(-1, 3)
        self._level = np.array([room.level for room in scene.rooms])
        self._levels = sorted({room.level for room in scene.rooms})
        self._floors = [float(np.median(self._lo[self._level == v, 2])) for v in self._levels]  # [levels] metres
        portals = [p for p in connectivity.portals if all(r in self._index for r in p.rooms) and len(set(p.rooms)) == 2]
        self._portals = tuple(portals)  # portal k has ends 2k and 2k + 1
        self._end_xyz = np.array([end for p in portals for end in p.ends], np.float64).reshape(-1, 3)  # [ends, 3]
        self._end_room = np.array([self._index[r] for p in portals for r in p.rooms], np.intp)  # [ends]
        self._room_ends = [np.flatnonzero(self._end_room == k) for k in range(len(self._ids))]
        width = max([1, *(len(e) for e in self._room_ends)])
        self._padded = np.full((len(self._ids), width), -1, np.intp)  # [rooms, most ends] end indices, -1: none
        for k, ends in enumerate(self._room_ends):
            self._padded[k, : len(ends)] = ends
        self._graph = self._build(np.array([p.cost for p in portals], np.float64))

    def _build(self, costs: FloatArray) -> csr_matrix:
        """The ``[ends, ends]`` sparse graph: straight lines between a room's ends, each portal's cost (at least
        its ends' XY distance) between its two ends; both directions stored."""
        rows, cols, weights = [], [], []
        for members in self._room_ends:
            if len(members) > 1:
                d = _straight(self._end_xyz[members, :2], self._end_xyz[members, :2])
                i, j = np.nonzero(~np.eye(len(members), dtype=bool))
                rows.append(members[i])
                cols.append(members[j])
                weights.append(d[i, j])
        first = np.arange(0, len(self._end_xyz), 2)
        gap = np.linalg.norm(self._end_xyz[first, :2] - self._end_xyz[first + 1, :2], axis=1)
        cost = np.maximum(costs, gap)
        rows += [first, first + 1]
        cols += [first + 1, first]
        weights += [cost, cost]
        return _min_graph(np.concatenate(rows), np.concatenate(cols), np.concatenate(weights), len(self._end_xyz))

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

    def _search(
        self,
        xy: FloatArray,
        rooms: IndexArray,
        limit: float = np.inf,
        predecessors: bool = False,
        nodes: IndexArray | None = None,
    ) -> tuple[FloatArray, NDArray[np.int32] | None]:
        """Dijkstra from each point (a virtual node joined to its room's ends): metres ``[n, ends]`` to every end
        (inf beyond ``limit``), and the predecessors ``[n, ends + n]`` when asked (virtual node ``ends + i``).
        ``nodes``: search the graph of these ends only (sorted); the columns are then theirs."""
        graph = self._graph if nodes is None else self._graph[nodes][:, nodes]
        local = None if nodes is None else np.full(len(self._end_xyz), -1, np.intp)
        if local is not None and nodes is not None:
            local[nodes] = np.arange(len(nodes))
        ends, count = graph.shape[0], len(xy)
        joins, legs = [], []
        for p, r in zip(xy, rooms.tolist(), strict=True):
            members = self._room_ends[r] if local is None else self._room_ends[r][local[self._room_ends[r]] >= 0]
            joins.append(members if local is None else local[members])
            legs.append(np.linalg.norm(self._end_xyz[members, :2] - p, axis=1))
        sizes = np.array([len(leg) for leg in legs], np.intp)
        indptr = np.concatenate([graph.indptr, graph.indptr[-1] + np.cumsum(sizes)])
        indices = np.concatenate([graph.indices, *joins]).astype(np.int32)
        data = np.concatenate([graph.data, *legs])
        augmented = csr_matrix((data, indices, indptr), shape=(ends + count, ends + count))
        result = dijkstra(
            augmented, directed=True, indices=np.arange(ends, ends + count), limit=limit,
            return_predecessors=predecessors,
        )  # fmt: skip
        if predecessors:
            dist, pred = result
            return np.asarray(dist[:, :ends], np.float64), np.asarray(pred, np.int32)
        return np.asarray(result[:, :ends], np.float64), None

    def _from_ends(self, rows: FloatArray, xy: FloatArray, rooms: IndexArray) -> FloatArray:
        """``[len(rows), n]`` metres: ``rows`` ``[m, ends]`` (metres to every end) continued from the ends of each
        point's room to the point (``xy`` ``[n, 2]``, ``rooms`` ``[n]``)."""
        ends = self._padded[rooms]  # [n, k]
        leg = np.linalg.norm(self._end_xyz[ends, :2] - xy[:, None, :], axis=2) if len(self._end_xyz) else ends * 0.0
        leg = np.where(ends >= 0, leg, np.inf)
        out = np.full((len(rows), len(xy)), np.inf)
        if len(self._end_xyz) == 0 or len(rows) == 0:
            return out
        step = max(1, CHUNK_ELEMENTS // max(1, len(rows) * ends.shape[1]))
        for lo in range(0, len(xy), step):
            part = slice(lo, lo + step)
            out[:, part] = np.min(rows[:, ends[part]] + leg[None, part], axis=2)
        return out

    def distances(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> FloatArray:
        """Shortest walking metres ``[len(sources), len(targets)]`` between (point, room id) pairs; inf where
        unreachable. Dijkstra runs from the smaller side (distances are symmetric)."""
        s_xy, s_room = self._points(sources)
        t_xy, t_room = self._points(targets)
        if len(s_room) and np.all(s_room == s_room[0]) and np.all(t_room == s_room[0]):
            return _straight(s_xy, t_xy)  # within a room the straight line is the shortest walk
        if len(t_xy) < len(s_xy):
            return self._distances(t_xy, t_room, s_xy, s_room).T
        return self._distances(s_xy, s_room, t_xy, t_room)

    def _distances(self, s_xy: FloatArray, s_room: IndexArray, t_xy: FloatArray, t_room: IndexArray) -> FloatArray:
        out = np.full((len(s_xy), len(t_xy)), np.inf)
        shared = np.intersect1d(s_room, t_room)
        if len(s_xy) and len(t_xy):
            step = max(1, CHUNK_ELEMENTS // max(1, len(self._end_xyz) + len(t_xy)))
            for lo in range(0, len(s_xy), step):
                part = slice(lo, lo + step)
                rows, _ = self._search(s_xy[part], s_room[part])
                out[part] = self._from_ends(rows, t_xy, t_room)
        for room in shared.tolist():  # within a room the straight line is the shortest walk
            here, there = np.flatnonzero(s_room == room), np.flatnonzero(t_room == room)
            out[np.ix_(here, there)] = _straight(s_xy[here], t_xy[there])
        return out

    def legs(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> FloatArray:
        """Shortest walking metres ``[n]`` from each source to the target beside it (inf where unreachable):
        Dijkstra bounded by ``LEG_REACH`` of the straight line first, then unbounded where that found none."""
        s_xy, s_room = self._points(sources)
        t_xy, t_room = self._points(targets)
        if len(s_xy) != len(t_xy):
            raise ValueError(f"legs pairs sources with targets: {len(s_xy)} and {len(t_xy)}")
        straight = np.linalg.norm(s_xy - t_xy, axis=1)
        out = np.where(s_room == t_room, straight, np.inf)
        todo = np.flatnonzero(s_room != t_room) if len(self._end_xyz) else np.zeros(0, np.intp)
        scale = np.floor(np.log2(np.maximum(straight[todo], LEG_SCALE_M) / LEG_SCALE_M))
        todo = todo[np.argsort(scale, kind="stable")]  # legs of one length class together, in the given order
        for bounded in (True, False):
            step = max(1, min(LEG_CHUNK, CHUNK_ELEMENTS // max(1, len(self._end_xyz) + 1)))
            for lo in range(0, len(todo), step):  # chunks of consecutive pairs: nearby in a sweep
                part = todo[lo : lo + step]
                if bounded:
                    limit = LEG_REACH[0] * float(straight[part].max()) + LEG_REACH[1]
                    near = self._tree.query_ball_point(s_xy[part], r=limit)  # a walk that long stays this near
                    nodes = np.unique(np.concatenate([np.asarray(n, np.intp) for n in near]))
                    rows, _ = self._search(s_xy[part], s_room[part], limit, nodes=nodes)
                    out[part] = self._paired(rows, t_xy[part], t_room[part], nodes)
                else:
                    rows, _ = self._search(s_xy[part], s_room[part])
                    out[part] = self._paired(rows, t_xy[part], t_room[part])
            todo = todo[~np.isfinite(out[todo])]
            if len(todo) == 0:
                break
        return out

    @cached_property
    def _tree(self) -> cKDTree:
        """A k-d tree of the ends' XY (imported here: only ``legs`` needs scipy.spatial, slow to import)."""
        from scipy.spatial import cKDTree

        return cKDTree(self._end_xyz[:, :2])

    def _paired(
        self, rows: FloatArray, xy: FloatArray, rooms: IndexArray, nodes: IndexArray | None = None
    ) -> FloatArray:
        """``[n]`` metres: row i of ``rows`` ``[n, ends]`` (or ``[n, len(nodes)]``: the columns of ``nodes``)
        continued from the ends of point i's room to point i."""
        ends = self._padded[rooms]  # [n, k]
        leg = np.linalg.norm(self._end_xyz[np.maximum(ends, 0), :2] - xy[:, None, :], axis=2)
        if nodes is not None:
            local = np.full(len(self._end_xyz) + 1, -1, np.intp)  # the last entry: the padding's -1
            local[nodes] = np.arange(len(nodes))
            ends = local[ends]
        picked = np.take_along_axis(rows, np.maximum(ends, 0), axis=1)  # [n, k]
        return np.min(np.where(ends >= 0, picked + leg, np.inf), axis=1)

    def _chain(self, a: Vec3, room_a: str, b: Vec3, room_b: str, limit: float = np.inf) -> list[int] | None:
        """The portal ends (indices, in walking order) of the shortest walk from ``a`` to ``b``: empty within a
        room, None when ``b`` cannot be reached (within ``limit`` metres: a bound the search stops at)."""
        (a_xy, b_xy), (ra, rb) = self._points([(a, room_a), (b, room_b)])
        if ra == rb:
            return []
        stops = self._room_ends[rb]
        if not len(stops) or not len(self._room_ends[ra]):
            return None
        rows, pred = self._search(a_xy[None], np.array([ra]), limit, predecessors=True)
        assert pred is not None
        total = rows[0, stops] + np.linalg.norm(self._end_xyz[stops, :2] - b_xy, axis=1)
        if not np.isfinite(total.min()):
            return None
        chain, origin = [int(stops[int(np.argmin(total))])], len(self._end_xyz)
        while (before := int(pred[0, chain[-1]])) != origin:
            chain.append(before)
        return chain[::-1]

    def path(self, a: Vec3, room_a: str, b: Vec3, room_b: str) -> list[Vec3]:
        """The shortest polyline from ``a`` to ``b`` (metres; portal ends in between, repeats dropped);
        empty when ``b`` cannot be reached."""
        chain = self._chain(a, room_a, b, room_b)
        if chain is None:
            return []
        ends = [(float(x), float(y), float(z)) for x, y, z in self._end_xyz[chain]]
        return _dedupe([a, *ends, b])

    def crossings(
        self, a: Vec3, room_a: str, b: Vec3, room_b: str, limit: float = np.inf
    ) -> list[tuple[Portal, bool]] | None:
        """The portals the shortest walk from ``a`` to ``b`` goes through, in order, each with True where it is
        walked from ``portal.rooms[1]`` to ``portal.rooms[0]``; None when ``b`` cannot be reached within
        ``limit`` metres (a known length of the walk bounds the search: large buildings stay fast)."""
        chain = self._chain(a, room_a, b, room_b, limit)
        if chain is None:
            return None
        steps = itertools.pairwise(chain)
        return [(self._portals[e // 2], e % 2 == 1) for e, f in steps if e // 2 == f // 2]


def _straight(a: FloatArray, b: FloatArray) -> FloatArray:
    """Euclidean distances ``[len(a), len(b)]`` between the rows of ``a`` and ``b``."""
    return np.sqrt(np.maximum(np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=2), 0.0))


def _min_graph(rows: IndexArray, cols: IndexArray, weights: FloatArray, size: int) -> csr_matrix:
    """A CSR graph keeping the smallest weight of repeated edges (zero weights stay edges)."""
    order = np.lexsort((weights, cols, rows))
    rows, cols, weights = rows[order], cols[order], weights[order]
    first = np.ones(len(rows), bool)
    first[1:] = (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1])
    rows, cols, weights = rows[first], cols[first], weights[first]
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=size))])
    return csr_matrix((weights, cols, indptr), shape=(size, size))


def _dedupe(points: list[Vec3]) -> list[Vec3]:
    """``points`` without consecutive repeats."""
    return [p for k, p in enumerate(points) if k == 0 or p != points[k - 1]]
