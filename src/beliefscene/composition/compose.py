"""Blind-node placement: every blind node of a room gets a cell, a position and its ranked search list.

Heatmaps of one room are ``[C, S, S]`` (of a scene ``[rooms, C, S, S]``), values in [0, 1]; the grid
convention is the one of ``beliefscene.core.heatmaps`` (row = y, col = x, origin (x_min, y_min)). Where
an object of a class stands (its height, what it stands on, what is on a wall) is ``core.classes``'.
The rules and their thresholds are explained in ``docs/composition.md``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import NDArray

from beliefscene.composition.plans import half_size_prior, plan_scores
from beliefscene.composition.room_layout import EMPTY
from beliefscene.composition.support import (
    Boxes,
    admissible,
    blind_obstacles,
    cell_poses,
    neighbour_rooms,
    neighbour_wall_ok,
    node_size,
    obstacles,
    rules,
)
from beliefscene.core.classes import CLASS_SIZE_M, DEFAULT_SIZE_M, FACTS, OTHER_CLASSES
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.labels import CLASSES, OTHER, map_label
from beliefscene.core.scene import BlindNode, Candidate, Room, SceneGraph

CANDIDATES = 8
"""Length of each placed blind node's ranked search list (``candidates`` in the completed JSON)."""

SHARPNESS = 2.0
"""Blind nodes go to the admissible pose of least expected distance to an object drawn from the class's map
raised to this power (1: the map as it is, its weighted median; infinity: the pose nearest its best cell);
chosen on the procedural validation split (``docs/composition.md``)."""

MIN_DISTANCE_M = 0.6
"""Instances of one class are at least this far apart (cell centres, metres) while cells allow it."""


def inside_mask(room: Room, grid: int) -> NDArray[np.bool_]:
    """``[S, S]`` cells whose centre lies inside the room's floor polygon (all cells without one)."""
    if not room.polygon or len(room.polygon) < 3:
        return np.ones((grid, grid), bool)
    xs, ys = cell_centres(room.bounds, grid)
    px, py = np.meshgrid(xs, ys)  # [S, S] each, row = y
    points = np.stack([px.ravel(), py.ravel()], axis=1)
    mask = PolygonPath(np.asarray(room.polygon, np.float64)).contains_points(points, radius=1e-9).reshape(grid, grid)
    return mask if mask.any() else np.ones((grid, grid), bool)


def expected_distance(
    points: NDArray[np.floating],
    scores: NDArray[np.floating],
    inside: NDArray[np.bool_],
    centres: tuple[NDArray[np.floating], NDArray[np.floating]],
    sharpness: float = SHARPNESS,
) -> NDArray[np.float64]:
    """``[m]``: the expected XY distance (metres) from each of m points ``[m, 2]`` to an object standing in a
    cell drawn with weights ``scores ** sharpness`` (``[S, S]``, the ``inside`` cells only; all alike where
    the map is zero), the cells' centres ``centres`` (x and y, ``[S, S]`` each)."""
    q = np.where(inside, np.clip(np.asarray(scores, np.float64), 0.0, None), 0.0)
    weights = (q / q.max()) ** sharpness if q.max() > 0 else inside.astype(np.float64)
    keep = np.flatnonzero(weights.ravel() > 1e-6)  # a few dozen cells carry the weight that matters
    w = weights.ravel()[keep] / weights.ravel()[keep].sum()
    x, y = (np.asarray(c, np.float64).ravel()[keep] for c in centres)
    points = np.asarray(points, np.float64)
    return np.hypot(points[:, 0, None] - x[None], points[:, 1, None] - y[None]) @ w


def _eligible(space: NDArray[np.bool_], taken: NDArray[np.bool_], near: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The cells of ``space`` ``[S, S]`` an instance may take: not ``taken`` by another blind node and not
    ``near`` one of its class; else not taken; else any (more instances than cells: they share cells)."""
    for eligible in (space & ~taken & ~near, space & ~taken):
        if eligible.any():
            return eligible
    return space.copy()


Plan = tuple[NDArray[np.int64], NDArray[np.float64]]
"""A class's search plan in a room (``plan_cells``): the first cells (flat indices) and their probabilities."""


def ranking_class(node: BlindNode, index: Mapping[str, int]) -> int | None:
    """The class index (in ``index``: class name -> index) whose map ranks the cells of a blind node:
    its class, ``EMPTY`` for an ``other`` node (the mean map of ``OTHER_CLASSES``), None for a label
    that is no class (it stays unplaced)."""
    label = node.class_name
    if label is not None and label in index:
        return index[label]
    if node.label == OTHER and any(name in index for name in OTHER_CLASSES):
        return EMPTY
    return None


def ranking_maps(
    room: Room, maps: NDArray[np.floating], classes: Sequence[str] = CLASSES
) -> dict[int, NDArray[np.float64]]:
    """The map ``[S, S]`` that ranks the cells of the room's unplaced blind nodes, per ``ranking_class``
    (``maps`` ``[C, S, S]``: the room's search maps, else its occupancy maps), in blind-node order."""
    index = {name: i for i, name in enumerate(classes)}
    others = [index[name] for name in OTHER_CLASSES if name in index]
    out: dict[int, NDArray[np.float64]] = {}
    for node in room.blind:
        if node.position is None and (c := ranking_class(node, index)) is not None and c not in out:
            out[c] = np.asarray(maps[c] if c != EMPTY else np.mean(maps[others], axis=0), np.float64)
    return out


def size_priors(room: Room, ranked: Sequence[int], classes: Sequence[str], grid: int) -> NDArray[np.float64]:
    """``[M, K]``: ``plans.half_size_prior`` of the ranking classes ``ranked`` (``ranking_class``;
    ``EMPTY``: an ``other`` object, of the default size) in ``room``."""
    low, high = room.bounds.min, room.bounds.max
    extents = np.tile([high[0] - low[0], high[1] - low[1]], (len(ranked), 1))
    return half_size_prior([classes[c] if c != EMPTY else OTHER for c in ranked], extents, grid)


def plan_cells(
    distribution: NDArray[np.floating],
    inside: NDArray[np.bool_],
    k: int = CANDIDATES,
    size_prior: NDArray[np.floating] | None = None,
) -> Plan:
    """The first ``k`` cells (flat indices) of the search plan (``plans.plan_scores``, with the size
    prior ``[K]`` of ``plans.half_size_prior``; None: none) of one class's search distribution
    ``[S, S]`` over the cells inside the room, and the distribution's probability of each
    (renormalised over the inside cells)."""
    prior = None if size_prior is None else np.asarray(size_prior)[None]
    return plan_cells_batch(np.asarray(distribution)[None], np.asarray(inside)[None], k, prior)[0]


def plan_cells_batch(
    distributions: NDArray[np.floating],
    inside: NDArray[np.bool_],
    k: int = CANDIDATES,
    size_prior: NDArray[np.floating] | None = None,
) -> list[Plan]:
    """``plan_cells`` of M distributions ``[M, S, S]`` with their rooms' inside cells ``[M, S, S]`` and
    size priors ``[M, K]``, in one ``plan_scores`` call (the same cells and probabilities as one by
    one, several times faster)."""
    m = len(distributions)
    if m == 0:
        return []
    inside = np.asarray(inside, bool)
    q = np.where(inside, np.clip(np.asarray(distributions, np.float64), 0.0, None), 0.0)
    total = q.reshape(m, -1).sum(1)[:, None, None]
    counts = inside.reshape(m, -1).sum(1)
    q = np.where(total > 0, q / np.where(total > 0, total, 1.0), inside / counts[:, None, None])
    scores = plan_scores(q, limit=k, size_prior=size_prior).reshape(m, -1)  # its first k cells are all it needs
    order = np.argsort(-scores, axis=1, kind="stable")
    flat = q.reshape(m, -1)
    return [(order[i, : min(k, int(counts[i]))], flat[i, order[i, : min(k, int(counts[i]))]]) for i in range(m)]


def candidates_at(
    cells: tuple[NDArray[np.int64], NDArray[np.float64]],
    xs: NDArray[np.floating],
    ys: NDArray[np.floating],
    z: float,
) -> tuple[Candidate, ...]:
    """``plan_cells``' cells as candidates at the cell centres (``xs``/``ys``: centre coordinates,
    ``z``: height), best first: by the search distribution's probability (ties: plan order)."""
    order, probabilities = cells
    grid = len(xs)
    ranked = np.argsort(-np.asarray(probabilities, np.float64), kind="stable")
    return tuple(
        Candidate(position=(float(xs[order[k] % grid]), float(ys[order[k] // grid]), z),
                  cell=(int(order[k] // grid), int(order[k] % grid)), probability=float(probabilities[k]))
        for k in ranked
    )  # fmt: skip


def place_blind_nodes(
    room: Room,
    heatmaps: NDArray[np.floating],
    grid: int | None = None,
    classes: Sequence[str] = CLASSES,
    min_distance: float = MIN_DISTANCE_M,
    source: str | Path | None = None,
    search: NDArray[np.floating] | None = None,
    plans: Mapping[int, Plan] | None = None,
    neighbours: Sequence[Room] = (),
) -> Room:
    """A new Room whose blind nodes are placed: each (label, count) becomes ``count`` BlindNodes with
    ``count=1``, a ``position`` (x, y, z), a ``size`` and ``yaw`` (the box it stands as), a ``cell``
    (row, col: the cell whose rule gave its pose) and its ``candidates`` (the top cells of the search
    list, best first).

    ``heatmaps`` ``[C, S, S]`` are the room's predicted occupancy maps; ``search`` ``[C, S, S]`` the model's
    search distributions (None: the occupancy maps), which rank the poses of each blind node. The support
    rules (``composition.support``) give every cell's poses (a wall point, a support's top, free floor); a
    pose is admissible when it is inside the room, between floor and ceiling and overlaps no observed
    object, doorway or blind node placed before. Per instance, greedily (structure first, ``_order``, then
    instances one by one), among the admissible poses of cells not yet given to another blind node and at
    least ``min_distance`` metres from the instances of the same class (relaxed when no cell is left), the
    one of least ``expected_distance`` under the class's map. A node with no admissible pose stays unplaced
    with one warning; so does a label that is no class (naming ``source``, the scene's file, when given).
    Placed input nodes are kept (and block the later ones). ``plans``: the search plans (``plan_cells``) of
    the classes of ``ranking_maps``, when already computed. ``neighbours``: the rooms an edge joins this one
    to: a door takes a pose in a wall shared with one of them (where the room shares one), a window one in a
    wall shared with none, where such a pose is admissible (``support.neighbour_wall_ok``; else any wall).
    """
    size = heatmaps.shape[-1]
    if grid is not None and grid != size:
        raise ValueError(f"grid {grid} does not match heatmaps of {size} x {size} cells")
    if all(node.position is not None for node in room.blind):  # nothing to place (most rooms)
        return replace(room, blind=tuple(room.blind))
    index = {name: i for i, name in enumerate(classes)}
    inside = inside_mask(room, size)
    xs, ys = cell_centres(room.bounds, size)
    px, py = np.meshgrid(xs, ys)
    taken = np.zeros((size, size), bool)
    placed: list[BlindNode] = []
    for node in room.blind:
        if node.cell is not None:
            taken[node.cell] = True
        if node.position is not None:
            placed.append(node)
    ranking = ranking_maps(room, heatmaps if search is None else search, classes)
    if plans is None:  # one search plan per class, all of the room's in one call
        maps = np.stack(list(ranking.values())) if ranking else np.zeros((0, size, size))
        prior = size_priors(room, list(ranking), classes, size)
        plans = dict(
            zip(ranking, plan_cells_batch(maps, np.broadcast_to(inside, maps.shape), size_prior=prior), strict=True)
        )
    placed_at: dict[int, list[tuple[int, int]]] = {}
    done_nodes: dict[int, list[BlindNode]] = {}
    for k in sorted(range(len(room.blind)), key=lambda k: _order(room.blind[k].label)):
        node = room.blind[k]
        out = done_nodes.setdefault(k, [])
        if node.position is not None:
            out.append(node)
            continue
        c = ranking_class(node, index)  # EMPTY: ``other``, by OTHER_CLASSES
        if c is None:
            _warn(f"blind node label {node.label!r} is not a known class; kept unplaced", source, room)
            out.append(node)
            continue
        label = node.class_name or OTHER
        scores = ranking[c]
        fixed = obstacles(room, label)
        for done in range(max(1, node.count)):
            blocked = _stack(fixed, blind_obstacles(label, placed))
            # the room's own size of the class first; where nothing fits, the class's typical size
            typical = CLASS_SIZE_M.get(label, DEFAULT_SIZE_M)
            typical = (typical[0], typical[1], min(typical[2], max(room.bounds.size[2], 1e-3)))
            for box in dict.fromkeys([node_size(room, label), typical]):
                poses = cell_poses(room, label, size, box)
                ok = admissible(room, poses, blocked) & inside.ravel()[poses.cells]
                keep = ok & neighbour_wall_ok(label, poses.centres[:, :2], room, neighbours)
                ok = keep if keep.any() else ok  # where none is admissible, any wall
                if ok.any():
                    break
            if not ok.any():
                left = max(1, node.count) - done
                _warn(f"blind node {node.label!r}: no admissible cell ({' or '.join(rules(label))}); "
                      f"{left} instance(s) kept unplaced", source, room)  # fmt: skip
                out.append(replace(node, count=left))
                break
            allowed = np.zeros(size * size, bool)
            allowed[poses.cells[ok]] = True
            near = np.zeros((size, size), bool)
            for r, q in placed_at.get(c, []):
                near |= np.hypot(px - px[r, q], py - py[r, q]) < min_distance - 1e-9
            eligible = _eligible(allowed.reshape(size, size), taken, near).ravel()
            picks = np.flatnonzero(ok & eligible[poses.cells])
            best = int(picks[int(np.argmin(expected_distance(poses.centres[picks, :2], scores, inside, (px, py))))])
            cell = (int(poses.cells[best]) // size, int(poses.cells[best]) % size)
            centre = (float(poses.centres[best, 0]), float(poses.centres[best, 1]), float(poses.centres[best, 2]))
            taken[cell] = True
            placed_at.setdefault(c, []).append(cell)
            new = replace(node, count=1, position=centre, cell=cell, size=poses.size, yaw=float(poses.yaws[best]),
                          candidates=candidates_at(plans[c], xs, ys, centre[2]))  # fmt: skip
            placed.append(new)
            out.append(new)
    return replace(room, blind=tuple(n for k in range(len(room.blind)) for n in done_nodes[k]))


def _order(label: str) -> int:
    """The order blind nodes are placed in: structure first (doors, windows), then what hangs on the walls,
    then the rest (in their order in the room)."""
    facts = FACTS.get(map_label(label) or "")
    if facts is None:
        return 2
    return 0 if facts.opening else 1 if facts.stands == "wall" else 2


def _warn(problem: str, source: str | Path | None, room: Room) -> None:
    """One warning naming the scene's file and the room."""
    warnings.warn(str(BeliefSceneError(problem, source, f"room {room.id}")), BeliefSceneWarning, stacklevel=3)


def _stack(fixed: Boxes, more: Sequence[Boxes]) -> Boxes:
    """``fixed`` and ``more`` boxes as one."""
    parts = [fixed, *more]
    return Boxes(np.concatenate([b.centres for b in parts]), np.concatenate([b.halves for b in parts]),
                 np.concatenate([b.yaws for b in parts]))  # fmt: skip


def compose_scene(
    scene: SceneGraph,
    heatmaps: NDArray[np.floating],
    classes: Sequence[str] = CLASSES,
    source: str | Path | None = None,
    search: NDArray[np.floating] | None = None,
) -> SceneGraph:
    """The completed BSG: ``place_blind_nodes`` in every room; ``heatmaps`` (occupancy) and ``search``
    (None: occupancy) ``[rooms, C, S, S]`` in scene room order; ``source``: the scene's file, named in
    warnings. The input scene is not changed."""
    if heatmaps.shape[0] != len(scene.rooms):
        raise ValueError(f"{heatmaps.shape[0]} heatmap rooms for {len(scene.rooms)} scene rooms")
    if heatmaps.shape[1] != len(classes):
        raise ValueError(f"{heatmaps.shape[1]} heatmap classes for {len(classes)} class names")
    if search is not None and search.shape != heatmaps.shape:
        raise ValueError(f"search maps {search.shape} do not match the heatmaps {heatmaps.shape}")
    size = heatmaps.shape[-1]
    neighbours = neighbour_rooms(scene)
    rankings = [ranking_maps(room, maps if search is None else search[r], classes)
                for r, (room, maps) in enumerate(zip(scene.rooms, heatmaps, strict=True))]  # fmt: skip
    pairs = [(r, c) for r, ranking in enumerate(rankings) for c in ranking]
    plans: list[dict[int, Plan]] = [{} for _ in scene.rooms]
    if pairs:  # the search plans of every room and class, in one call
        inside = {r: inside_mask(scene.rooms[r], size) for r, _ in pairs}
        prior = np.concatenate([size_priors(scene.rooms[r], [c], classes, size) for r, c in pairs])
        batch = plan_cells_batch(
            np.stack([rankings[r][c] for r, c in pairs]), np.stack([inside[r] for r, _ in pairs]), size_prior=prior
        )
        for (r, c), plan in zip(pairs, batch, strict=True):
            plans[r][c] = plan
    rooms = tuple(
        place_blind_nodes(
            room, maps, classes=classes, source=source,
            search=None if search is None else search[r], plans=plans[r], neighbours=neighbours[room.id],
        )
        for r, (room, maps) in enumerate(zip(scene.rooms, heatmaps, strict=True))
    )  # fmt: skip
    return replace(scene, rooms=rooms)


def count_placed(scene: SceneGraph) -> tuple[int, int]:
    """(placed, unplaced) blind-node instances of a scene."""
    placed = sum(1 for room in scene.rooms for b in room.blind if b.position is not None)
    unplaced = sum(b.count for room in scene.rooms for b in room.blind if b.position is None)
    return placed, unplaced
