"""Blind-node placement: every blind node of a room gets a cell, a position and its ranked search list.

Heatmaps of one room are ``[C, S, S]`` (of a scene ``[rooms, C, S, S]``), values in [0, 1]; the grid
convention is the one of ``beliefscene.core.heatmaps`` (row = y, col = x, origin (x_min, y_min)). Where
an object of a class stands (its height, what it stands on, what is on a wall) is ``core.classes``'.
The rules and their thresholds are explained in ``docs/composition.md``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import NDArray

from beliefscene.composition.plans import half_size_prior, plan_scores
from beliefscene.composition.room_layout import EMPTY, layout
from beliefscene.core.classes import (
    CLASS_HEIGHT_M,
    DEFAULT_HEIGHT_M,
    OPENINGS,
    OTHER_CLASSES,
    SUPPORT_CLASSES,
    TABLETOP_HALF_HEIGHT_M,
    WALL_MOUNTED,
)
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.heatmaps import cell_centres, object_footprints
from beliefscene.core.labels import CLASSES, OTHER, map_label
from beliefscene.core.scene import BlindNode, Candidate, Room, SceneGraph

SIMILAR_FRACTION = 0.10
"""A free cell is "similar" to the best cell when its probability is within 10 % of the best."""

CANDIDATES = 8
"""Length of each placed blind node's ranked search list (``candidates`` in the completed JSON)."""

MIN_DISTANCE_M = 0.6
"""Instances of one class are at least this far apart (cell centres, metres) while cells allow it."""

BESIDE_M = 1.0
BESIDE_SHARE = 0.1
"""A blind node whose best cell overlaps a piece of observed floor furniture that is no support (a sofa,
a bed; not a table, which chairs go under and lamps on) goes to the best free cell within ``BESIDE_M``
metres holding at least ``BESIDE_SHARE`` of that cell's probability (beside the sofa, not at its edge),
when there is one. Cells whose centre is inside such furniture are never taken (``blocking``)."""
MAX_SUPPORT_TOP_M = 1.5
"""A support object whose top is higher above the floor (a tall shelf or wardrobe) is nothing a table-top
object is put on: no table-top blind node is placed inside its footprint (``blocking``), and none is lifted
onto it."""
FOOTPRINT_TOLERANCE_M = 1e-6
"""A cell centre this close to an observed object's footprint counts as inside it (``centre_footprints``)."""


def inside_mask(room: Room, grid: int) -> NDArray[np.bool_]:
    """``[S, S]`` cells whose centre lies inside the room's floor polygon (all cells without one)."""
    if not room.polygon or len(room.polygon) < 3:
        return np.ones((grid, grid), bool)
    xs, ys = cell_centres(room.bounds, grid)
    px, py = np.meshgrid(xs, ys)  # [S, S] each, row = y
    points = np.stack([px.ravel(), py.ravel()], axis=1)
    mask = PolygonPath(np.asarray(room.polygon, np.float64)).contains_points(points, radius=1e-9).reshape(grid, grid)
    return mask if mask.any() else np.ones((grid, grid), bool)


def object_masks(room: Room, grid: int) -> NDArray[np.bool_]:
    """Footprints ``[n, S, S]`` of all the room's observed objects (known and unknown labels)."""
    return object_footprints(room.bounds, room.objects, grid)


def _union(masks: NDArray[np.bool_], size: int) -> NDArray[np.bool_]:
    """``[S, S]`` cells covered by any of ``masks`` ``[n, S, S]``."""
    return np.asarray(masks.any(axis=0), bool) if len(masks) else np.zeros((size, size), bool)


def _supports(room: Room) -> NDArray[np.bool_]:
    """``[n]`` whether each observed object is a surface table-top objects stand on: a support class of
    known size whose top is at most ``MAX_SUPPORT_TOP_M`` above the floor."""
    floor = room.bounds.min[2]
    return np.array(
        [map_label(o.label) in SUPPORT_CLASSES and o.size is not None
         and o.position[2] + o.size[2] / 2 - floor <= MAX_SUPPORT_TOP_M for o in room.objects],
        bool,
    )  # fmt: skip


def centre_footprints(room: Room, grid: int) -> NDArray[np.bool_]:
    """``[n, S, S]`` cells whose centre lies inside (or within ``FOOTPRINT_TOLERANCE_M`` of) each observed
    object's oriented footprint, none for an object without a size: where a blind node placed at the cell
    (its position is the cell centre) would stand inside the object. ``object_masks`` holds every cell the
    footprint overlaps, these only the cells it covers the centre of."""
    xs, ys = cell_centres(room.bounds, grid)
    out = np.zeros((len(room.objects), grid, grid), bool)
    keep = [k for k, o in enumerate(room.objects) if o.size is not None]
    if not keep:
        return out
    sized = [room.objects[k] for k in keep]
    centres = np.array([o.position[:2] for o in sized], np.float64)  # [m, 2]
    halves = np.abs(np.array([o.size[:2] for o in sized if o.size is not None], np.float64)) / 2  # [m, 2]
    cos = np.array([math.cos(o.yaw) for o in sized])[:, None, None]  # as the evaluation computes them
    sin = np.array([math.sin(o.yaw) for o in sized])[:, None, None]
    x = xs[None, None, :] - centres[:, 0, None, None]  # [m, 1, S]
    y = ys[None, :, None] - centres[:, 1, None, None]  # [m, S, 1]
    u, v = cos * x + sin * y, -sin * x + cos * y  # the cell centres in each object's frame, [m, S, S]
    tolerance = halves[:, :, None, None] + FOOTPRINT_TOLERANCE_M
    out[keep] = (np.abs(u) <= tolerance[:, 0]) & (np.abs(v) <= tolerance[:, 1])
    return out


def blocking(room: Room, label: str | None, supports: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """``[n]`` whether a blind node of class ``label`` may not be placed inside each observed object (its
    position in the object's footprint, ``centre_footprints``). Every object of a known class with a size
    blocks (another of the node's own class too: a hidden chair is not where a chair is seen), but doors and
    windows (``classes.OPENINGS``: openings one walks through) and, for a table-top class, a support it stands on
    (``SUPPORT_CLASSES`` no higher than ``MAX_SUPPORT_TOP_M``, ``_supports``: a lamp on the table, at its top).
    Objects of no class (walls, floors, rugs, a bottle) block nothing. ``supports``: ``_supports(room)``,
    when at hand."""
    supports = _supports(room) if supports is None else supports
    tabletop = label in TABLETOP_HALF_HEIGHT_M
    classes = [map_label(o.label) for o in room.objects]
    out = [
        o.size is not None and c is not None and c not in OPENINGS and not (tabletop and support)
        for o, c, support in zip(room.objects, classes, supports, strict=True)
    ]  # fmt: skip
    return np.array(out, bool).reshape(len(room.objects))


def placement_height(room: Room, label: str, cell: tuple[int, int], covers: NDArray[np.bool_]) -> float:
    """z (metres) of a placed blind node: for a table-top class whose cell centre is on a support object
    (``covers``: ``centre_footprints``; a support: ``_supports``), the highest such support's top plus the
    class's half height, else the class's typical centre height above the floor; clamped to the room's z
    range."""
    floor, ceiling = room.bounds.min[2], room.bounds.max[2]
    z = floor + CLASS_HEIGHT_M.get(label, DEFAULT_HEIGHT_M)
    if label in TABLETOP_HALF_HEIGHT_M:
        tops = [
            obj.position[2] + obj.size[2] / 2
            for obj, cover, support in zip(room.objects, covers, _supports(room), strict=True)
            if cover[cell] and support and obj.size is not None
        ]
        if tops:
            z = max(tops) + TABLETOP_HALF_HEIGHT_M[label]
    return float(min(max(z, floor), max(floor, ceiling)))


def _pick_cell(
    scores: NDArray[np.floating],
    eligible: NDArray[np.bool_],
    occupied: NDArray[np.bool_],
    open_space: NDArray[np.bool_],
    similar_fraction: float,
) -> tuple[int, int]:
    """The cell for one instance among ``eligible`` ``[S, S]`` cells (see ``place_blind_nodes``)."""
    grid = scores.shape[0]
    best = float(scores[eligible].max())
    similar = eligible & (scores >= best * (1.0 - similar_fraction) - 1e-12)
    free = similar & ~occupied
    # a free similar cell beats any occupied one; else the best cell, occupied or not
    pool = free if free.any() else eligible & (scores >= best - 1e-12)
    preferred = pool & open_space
    pool = preferred if preferred.any() else pool
    rows, cols = np.nonzero(pool)
    centre = (grid - 1) / 2
    # highest probability, then nearest the room's centre, then lowest (row, col)
    order = np.lexsort((cols, rows, (rows - centre) ** 2 + (cols - centre) ** 2, -scores[rows, cols]))
    return int(rows[order[0]]), int(cols[order[0]])


def _eligible(space: NDArray[np.bool_], taken: NDArray[np.bool_], near: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The cells of ``space`` ``[S, S]`` an instance may take: not ``taken`` by another blind node and not
    ``near`` one of its class; else not taken; else any (more instances than cells: they share cells)."""
    for eligible in (space & ~taken & ~near, space & ~taken):
        if eligible.any():
            return eligible
    return space.copy()


def _nearest_cell(
    scores: NDArray[np.floating],
    eligible: NDArray[np.bool_],
    cell: tuple[int, int],
    px: NDArray[np.floating],
    py: NDArray[np.floating],
) -> tuple[int, int]:
    """The ``eligible`` ``[S, S]`` cell nearest ``cell`` (centre to centre; ``px`` / ``py``: the cell centres
    ``[S, S]``), then of the highest probability, then the lowest (row, col)."""
    rows, cols = np.nonzero(eligible)
    distance = np.round(np.hypot(px[rows, cols] - px[cell], py[rows, cols] - py[cell]), 9)
    order = np.lexsort((cols, rows, -scores[rows, cols], distance))
    return int(rows[order[0]]), int(cols[order[0]])


Plan = tuple[NDArray[np.int64], NDArray[np.float64]]
"""A class's search plan in a room (``plan_cells``): the first cells (flat indices) and their probabilities."""


def ranking_class(node: BlindNode, index: Mapping[str, int]) -> int | None:
    """The class index (in ``index``: class name -> index) whose map ranks the cells of a blind node:
    its class, ``EMPTY`` for an ``other`` node (the mean map of ``OTHER_CLASSES``), None for a label
    that is no class (it stays unplaced)."""
    label = map_label(node.label)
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
    ``z``: height), in plan order (the order to visit them, not sorted by probability)."""
    order, probabilities = cells
    grid = len(xs)
    return tuple(
        Candidate(position=(float(xs[i % grid]), float(ys[i // grid]), z), cell=(int(i // grid), int(i % grid)),
                  probability=float(p))
        for i, p in zip(order, probabilities, strict=True)
    )  # fmt: skip


def place_blind_nodes(
    room: Room,
    heatmaps: NDArray[np.floating],
    grid: int | None = None,
    threshold: float | None = None,
    classes: Sequence[str] = CLASSES,
    min_distance: float = MIN_DISTANCE_M,
    similar_fraction: float = SIMILAR_FRACTION,
    source: str | Path | None = None,
    search: NDArray[np.floating] | None = None,
    plans: Mapping[int, Plan] | None = None,
) -> Room:
    """A new Room whose blind nodes are placed: each (label, count) becomes ``count`` BlindNodes with
    ``count=1``, a ``position`` (x, y, z), a ``cell`` (row, col) and its ``candidates`` (the top cells
    of the search list).

    ``heatmaps`` ``[C, S, S]`` are the room's predicted occupancy maps (they decide the layout);
    ``search`` ``[C, S, S]`` the model's search distributions (None: the occupancy maps), which rank
    the cells of each blind node. Per instance, greedily (blind nodes in
    order, instances one by one): the candidate cells are inside the room, not yet given to another
    placed blind node (one instance per cell) and at least ``min_distance`` metres from the instances
    of the same class placed before (relaxed when no cell is left). Among them the cells within
    ``similar_fraction`` of the best probability of the class are "similar"; a free similar cell (no
    observed object's footprint; for a table-top class a support's footprint is free: it stands on it) is
    taken before an occupied one, and an occupied cell only when it is better than every free one by more
    than that margin. Within the similar free cells, cells that the
    layout (``threshold``) gives to the class itself or leaves empty ("open space") come first, then
    the highest probability. A cell at or in floor furniture goes beside it (``BESIDE_M``), and a node is
    never placed inside an observed object that ``blocking`` names for its class (a lamp is not in the
    sofa nor in a wardrobe, but on a table, at its top, and a chair under it): a cell whose centre is in
    one gives way to the nearest cell outside them all, however far (beside it); a node whose room has no
    such cell stays unplaced, as given. Unknown labels warn (naming ``source``, the scene's file, when given)
    and stay unplaced; placed input nodes are kept. ``plans``: the search plans (``plan_cells``) of
    the classes of ``ranking_maps``, when already computed (``compose_scene`` plans all rooms at once).
    """
    size = heatmaps.shape[-1]
    if grid is not None and grid != size:
        raise ValueError(f"grid {grid} does not match heatmaps of {size} x {size} cells")
    if all(node.position is not None for node in room.blind):  # nothing to place (most rooms)
        return replace(room, blind=tuple(room.blind))
    index = {name: i for i, name in enumerate(classes)}
    masks = object_masks(room, size)
    occupied = _union(masks, size)
    # a table-top class stands on a support: only the other objects' footprints are occupied for it
    supports = _supports(room)
    occupied_tabletop = _union(masks[~supports], size)
    # floor furniture but the supports (things stand on a table, chairs go under it) and what hangs on the
    # walls (a plant stands in front of a window): the beside rule's furniture
    floor = np.array([map_label(o.label) not in WALL_MOUNTED for o in room.objects], bool)
    furniture = _union(masks[floor & ~supports], size)
    covers = centre_footprints(room, size)
    inside = inside_mask(room, size)
    room_layout = layout(heatmaps, threshold)
    xs, ys = cell_centres(room.bounds, size)
    px, py = np.meshgrid(xs, ys)
    taken = np.zeros((size, size), bool)
    for node in room.blind:
        if node.cell is not None:
            taken[node.cell] = True
    ranking = ranking_maps(room, heatmaps if search is None else search, classes)
    if plans is None:  # one search plan per class, all of the room's in one call
        maps = np.stack(list(ranking.values())) if ranking else np.zeros((0, size, size))
        prior = size_priors(room, list(ranking), classes, size)
        plans = dict(
            zip(ranking, plan_cells_batch(maps, np.broadcast_to(inside, maps.shape), size_prior=prior), strict=True)
        )
    placed_at: dict[int, list[tuple[int, int]]] = {}
    out: list[BlindNode] = []
    for node in room.blind:
        if node.position is not None:
            out.append(node)
            continue
        c = ranking_class(node, index)  # EMPTY: ``other``, by OTHER_CLASSES
        if c is None:
            problem = BeliefSceneError(
                f"blind node label {node.label!r} is not a known class; kept unplaced", source, f"room {room.id}"
            )
            warnings.warn(str(problem), BeliefSceneWarning, stacklevel=2)
            out.append(node)
            continue
        label = map_label(node.label)
        scores = ranking[c]
        open_space = (room_layout == c) | (room_layout == EMPTY)
        # never inside an observed object (but on a support for a table-top class): no cell left, no place
        allowed = inside & ~_union(covers[blocking(room, label, supports)], size)
        if not allowed.any():
            out.append(node)
            continue
        for _ in range(max(1, node.count)):
            near = np.zeros((size, size), bool)
            for r, q in placed_at.get(c, []):
                near |= np.hypot(px - px[r, q], py - py[r, q]) < min_distance - 1e-9
            eligible = _eligible(inside, taken, near)
            blocked = occupied_tabletop if label in TABLETOP_HALF_HEIGHT_M else occupied
            cell = _pick_cell(scores, eligible, blocked, open_space, similar_fraction)
            if furniture[cell] or not allowed[cell]:
                # in or at a piece of furniture: beside it instead, when a free cell is near
                beside = eligible & allowed & ~blocked & (np.hypot(px - px[cell], py - py[cell]) <= BESIDE_M + 1e-9)
                beside &= scores >= BESIDE_SHARE * scores[cell]
                if beside.any():
                    cell = _pick_cell(scores, beside, blocked, open_space, similar_fraction)
            if not allowed[cell]:  # still inside it: the nearest cell outside every blocking object, however far
                cell = _nearest_cell(scores, _eligible(allowed, taken, near), cell, px, py)
            taken[cell] = True
            placed_at.setdefault(c, []).append(cell)
            z = placement_height(room, label or OTHER, cell, covers)
            position = (float(xs[cell[1]]), float(ys[cell[0]]), z)
            out.append(
                replace(node, count=1, position=position, cell=cell, candidates=candidates_at(plans[c], xs, ys, z))
            )
    return replace(room, blind=tuple(out))


def compose_scene(
    scene: SceneGraph,
    heatmaps: NDArray[np.floating],
    threshold: float | None = None,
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
            room, maps, threshold=threshold, classes=classes, source=source,
            search=None if search is None else search[r], plans=plans[r],
        )
        for r, (room, maps) in enumerate(zip(scene.rooms, heatmaps, strict=True))
    )  # fmt: skip
    return replace(scene, rooms=rooms)


def count_placed(scene: SceneGraph) -> tuple[int, int]:
    """(placed, unplaced) blind-node instances of a scene."""
    placed = sum(1 for room in scene.rooms for b in room.blind if b.position is not None)
    unplaced = sum(b.count for room in scene.rooms for b in room.blind if b.position is None)
    return placed, unplaced
