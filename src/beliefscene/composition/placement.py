"""Scene composition: room layouts from heatmaps, blind-node placement, blind-node proposals.

Heatmaps of one room are ``[C, S, S]`` (of a scene ``[rooms, C, S, S]``), values in [0, 1]; the grid
convention is the one of ``beliefscene.core.heatmaps`` (row = y, col = x, origin (x_min, y_min)).
The rules and their thresholds are explained in ``docs/composition.md``.
"""

from __future__ import annotations

import math
import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Protocol

import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import NDArray

from beliefscene.composition.calibration import calibrate
from beliefscene.composition.completeness import hidden_presence, miss_probability, room_frequencies
from beliefscene.composition.plans import half_size_prior, plan_scores
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.heatmaps import cell_centres, object_footprints
from beliefscene.core.labels import CLASSES, COCO_CLASSES, OTHER, coco_labelled_probability, map_label, map_room_type
from beliefscene.core.room_priors import geometry_log_likelihood, room_type_prior
from beliefscene.core.scene import BlindNode, Bounds, Candidate, Room, SceneGraph

EMPTY = -1
"""Layout value of an "empty" cell."""

RELATIVE_THRESHOLD = 0.5
"""Default layout threshold, relative to the room's peak: a cell is empty when no class reaches half
of the largest value of the room's heatmaps (the map's own scale; see ``resolve_threshold``)."""

MIN_THRESHOLD = 0.05
"""Floor of the default threshold: a room whose heatmaps never reach 0.1 (peak) shows nothing."""

SIMILAR_FRACTION = 0.10
"""A free cell is "similar" to the best cell when its probability is within 10 % of the best."""

CANDIDATES = 8
"""Length of each placed blind node's ranked search list (``candidates`` in the completed JSON)."""

MIN_DISTANCE_M = 0.6
"""Instances of one class are at least this far apart (cell centres, metres) while cells allow it."""

DEFAULT_HEIGHT_M = 0.5
CLASS_HEIGHT_M: dict[str, float] = {
    "bed": 0.3, "nightstand": 0.3, "chest_of_drawers": 0.5, "cabinet": 0.5, "shelf": 0.9, "sofa": 0.4,
    "chair": 0.45, "stool": 0.35, "bench": 0.25, "table": 0.38, "dining_table": 0.38, "desk": 0.38,
    "counter": 0.45, "tv": 1.0, "refrigerator": 0.9, "stove": 0.45, "oven": 0.45, "microwave": 1.05,
    "sink": 0.85, "toilet": 0.4, "bathtub": 0.3, "shower": 1.1, "towel": 1.0, "mirror": 1.5, "lamp": 0.8,
    "plant": 0.45, "vase": 0.9, "book": 0.8, "clock": 1.8, "picture": 1.6, "curtain": 1.3, "cushion": 0.5,
    "fireplace": 0.5, "window": 1.4, "door": 1.0,
}  # fmt: skip
"""Typical centre height above the floor (metres) of an object of each class standing where it usually
stands (floor, counter, wall)."""

"""Label of a blind node that maps to no class (``beliefscene.ontology.vocabulary``): placed by ``OTHER_CLASSES``."""

OTHER_CLASSES = ("vase", "book", "plant", "lamp", "cushion", "towel")
"""The small-object classes whose mean search map places an ``other`` blind node: a label that is no
class (a bottle, a teddy bear, a fire extinguisher) is most often a small loose thing, found where
small things stand (tables, counters, shelves, beds), not where the big furniture is."""

TABLETOP_HALF_HEIGHT_M: dict[str, float] = {
    "lamp": 0.25, "vase": 0.15, "book": 0.03, "microwave": 0.15, "tv": 0.3, "plant": 0.2, "clock": 0.1,
}  # fmt: skip
"""Classes that stand on furniture: placed on a support object's cell, their centre is the support's
top plus this half height."""

SUPPORT_CLASSES = frozenset(
    {"table", "dining_table", "desk", "counter", "nightstand", "chest_of_drawers", "cabinet", "shelf"}
)
WALL_MOUNTED = frozenset({"window", "door", "curtain", "picture", "mirror", "clock", "towel"})
"""Classes on the walls: their footprints do not push a blind node aside (``BESIDE_M``)."""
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

Layout = NDArray[np.int64]
"""``[S, S]`` class index per cell, ``EMPTY`` (-1) where empty."""


# --------------------------------------------------------------------------------------------- layout


def resolve_threshold(heatmaps: NDArray[np.floating], threshold: float | None = None) -> float:
    """The absolute threshold for one room's heatmaps ``[C, S, S]``.

    An explicit ``threshold`` is used as given. ``None`` means ``max(MIN_THRESHOLD, RELATIVE_THRESHOLD *
    peak)``: model outputs are occupancy probabilities whose scale varies with the room (a confident
    small room peaks near 1, a large uncertain one near 0.3), so a fixed number would empty some rooms
    and fill others; half the peak keeps each room's clear structure and drops its faint tails.
    """
    if threshold is not None:
        return float(threshold)
    peak = float(np.max(heatmaps)) if heatmaps.size else 0.0
    return max(MIN_THRESHOLD, RELATIVE_THRESHOLD * peak)


def argmax_layout(heatmaps: NDArray[np.floating]) -> Layout:
    """Per-cell ArgMax over classes, ``[C, S, S]`` -> ``[S, S]`` (ties: lowest class index)."""
    return np.asarray(np.argmax(heatmaps, axis=0), np.int64)


def layout(heatmaps: NDArray[np.floating], threshold: float | None = None) -> Layout:
    """The paper's room layout ``[S, S]``: ArgMax class per cell, ``EMPTY`` where the max < threshold.

    ``threshold`` is absolute; ``None`` is relative to the room's peak (``resolve_threshold``).
    """
    level = resolve_threshold(heatmaps, threshold)
    out = argmax_layout(heatmaps)
    out[np.max(heatmaps, axis=0) < level] = EMPTY
    return out


# ------------------------------------------------------------------------------------------ placement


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
    windows (``NOT_PROPOSED``: openings one walks through) and, for a table-top class, a support it stands on
    (``SUPPORT_CLASSES`` no higher than ``MAX_SUPPORT_TOP_M``, ``_supports``: a lamp on the table, at its top).
    Objects of no class (walls, floors, rugs, a bottle) block nothing. ``supports``: ``_supports(room)``,
    when at hand."""
    supports = _supports(room) if supports is None else supports
    tabletop = label in TABLETOP_HALF_HEIGHT_M
    classes = [map_label(o.label) for o in room.objects]
    out = [
        o.size is not None and c is not None and c not in NOT_PROPOSED and not (tabletop and support)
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
    """``[M, K]``: ``search.half_size_prior`` of the ranking classes ``ranked`` (``ranking_class``;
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
    """The first ``k`` cells (flat indices) of the search plan (``search.plan_scores``, with the size
    prior ``[K]`` of ``search.half_size_prior``; None: none) of one class's search distribution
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


# ------------------------------------------------------------------------------------------ proposals


class OntologyLike(Protocol):
    """What proposals need of an ontology: room types, class names and the matrix ``[R, C]``."""

    @property
    def rooms(self) -> tuple[str, ...]: ...

    @property
    def classes(self) -> tuple[str, ...]: ...

    @property
    def matrix(self) -> NDArray[np.floating]: ...


PROPOSAL_PROBABILITY = 0.25
"""Propose a class when the probability that one is there, unseen, reaches this. Chosen as the
threshold (0.05 steps) of the largest F1 on the procedural validation split of the 3 000-building
dataset (``python scripts/eval_proposals.py DATA --split val --thresholds ...``), no real data."""

PROPOSAL_EPSILON = 0.05
"""Added to Omega before the room-type likelihood, so one unexpected class does not veto a type."""

MAX_PROPOSALS = 4
"""At most this many proposed classes per room (the most probable)."""

COMPANIONS: dict[tuple[str, str], int] = {
    ("dining_table", "chair"): 4, ("table", "chair"): 2, ("desk", "chair"): 1, ("bed", "nightstand"): 2,
    ("sofa", "cushion"): 2,
}  # fmt: skip
"""Expected count of a class per observed anchor object (e.g. 4 chairs per dining table): a class
seen fewer times than that is proposed for the missing instances."""

REPEATS: dict[str, float] = {
    "book": 0.45, "cabinet": 0.08, "chair": 0.56, "clock": 0.05, "counter": 0.26, "curtain": 0.34, "cushion": 0.57,
    "desk": 0.19, "lamp": 0.42, "microwave": 0.08, "mirror": 0.03, "nightstand": 0.38, "picture": 0.46, "plant": 0.35,
    "shelf": 0.17, "table": 0.23, "toilet": 0.06, "towel": 0.45, "tv": 0.08, "vase": 0.43,
}  # fmt: skip
"""Objects that come in sets: the share of rooms holding one object of the class that hold two or
more, in the domain-randomised procedural world the model is trained on (``python
scripts/derive_repeats.py``; no real data; curtains counted per window). A seen class is proposed
once more when ``another_probability`` of its share reaches ``min_probability``."""

SEEN_SHARE = 2 / 3
"""Share of a room's objects a plain scene graph is taken to show, each object on its own: the
proposal protocol's (a third hidden). An expected class that was not seen is then probably absent;
0 would treat every unseen class as possibly there."""

NOT_PROPOSED: tuple[str, ...] = ("door", "window")
"""Structure, not objects a robot searches for: never proposed."""


def aligned_matrix(ontology: OntologyLike, classes: Sequence[str]) -> NDArray[np.float64]:
    """Omega ``[R, C]`` with columns in ``classes`` order (0 for classes the ontology lacks)."""
    source = {name: j for j, name in enumerate(ontology.classes)}
    matrix = np.asarray(ontology.matrix, np.float64)
    out = np.zeros((len(ontology.rooms), len(classes)), np.float64)
    known = [j for j, name in enumerate(classes) if name in source]
    out[:, known] = matrix[:, [source[classes[j]] for j in known]]
    return np.clip(out, 0.0, 1.0)


def room_type_posterior(
    observed: Sequence[str],
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    room_type: str | None = None,
    epsilon: float = PROPOSAL_EPSILON,
    omega: NDArray[np.float64] | None = None,
    bounds: Bounds | None = None,
    seen_share: float = 0.0,
    nameable: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """P(room type | observed classes, room box) ``[R]``.

    A known ``room_type`` of the ontology gives a one-hot posterior. Otherwise the prior of how
    common each type is in homes (``room_priors.room_type_prior``) times, per distinct observed
    class c, the likelihood ``epsilon + Omega[t, c]``; with ``seen_share`` s > 0, times, per class
    not observed, ``1 - s nameable_c Omega[t, c]`` (the chance it is absent or was missed;
    ``nameable`` ``[C]``: the chance the scene's labeller can name the class, default 1); with
    ``bounds``, times the likelihood of the box's area and aspect ratio
    (``room_priors.geometry_log_likelihood``). ``omega``: ``aligned_matrix(ontology, classes)``
    when the caller has it already.
    """
    rooms = list(ontology.rooms)
    mapped = known_type(room_type, ontology)
    if mapped is not None:
        post = np.zeros(len(rooms), np.float64)
        post[rooms.index(mapped)] = 1.0
        return post
    omega = aligned_matrix(ontology, classes) if omega is None else omega
    index = {name: j for j, name in enumerate(classes)}
    cols = sorted({index[c] for c in observed if c in index})
    log_post = np.log(room_type_prior(rooms))
    if cols:
        log_post += np.log(epsilon + omega[:, cols]).sum(axis=1)
    if seen_share > 0.0:
        unseen = np.setdiff1d(np.arange(len(classes)), cols)
        reach = seen_share * (np.ones(len(classes)) if nameable is None else nameable)[unseen]
        log_post += np.log1p(-reach * omega[:, unseen]).sum(axis=1)
    if bounds is not None:
        log_post += geometry_log_likelihood(bounds, rooms)
    post = np.exp(log_post - log_post.max())
    return np.asarray(post / post.sum(), np.float64)


def unseen_presence(
    room: Room,
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    use_room_type: bool = True,
    omega: NDArray[np.float64] | None = None,
    coco_probability: float | None = None,
    seen_share: float = SEEN_SHARE,
    calibrated: bool = True,
    nameable_only: bool = True,
    judge_completeness: bool = True,
) -> NDArray[np.float64]:
    """P(at least one instance of each class is in the room, unseen | what the room shows) ``[C]``.

    A class not seen, for ``nameable_only`` claims with ``judge_completeness``: ``completeness_presence``
    (the types' frequencies and the labeller's completeness, judged from the room; the room's ``type``
    when the ontology knows it and ``use_room_type``, else every type weighted by home frequency and the
    room's box). Otherwise, the labeller taken as complete: the room-type posterior
    (``room_type_posterior``) times the chance that the class is there (and nameable by the scene's
    labeller), given that it was not seen (``seen_share`` of the objects taken as seen). A seen class:
    ``another_probability`` of its ``REPEATS`` share. ``omega`` and ``coco_probability`` as for
    ``propose_room``. ``nameable_only``: count only instances the scene's labeller can name (a blind
    node it would report: the proposals), else every instance, named or not (where a robot should
    look: the building search; an object no label names was never going to be seen in the graph, so
    its absence says nothing). ``calibrated``: claims judging completeness go through
    ``calibration.calibrate``, the monotone map fitted on procedural validation data for their setting
    (room type inferred or known; ``docs/composition.md``); the others are raw.
    """
    if not 0.0 <= seen_share < 1.0:
        raise ValueError(f"seen_share must be in [0, 1), got {seen_share}")
    seen = {c for o in room.objects if (c := map_label(o.label)) is not None}
    if coco_probability is None:
        coco_probability = coco_labelled_probability(o.raw_label or o.label for o in room.objects)
    omega = aligned_matrix(ontology, classes) if omega is None else omega
    nameable = np.array([1.0 if name in COCO_CLASSES else 1.0 - coco_probability for name in classes])
    room_type = room.type if use_room_type else None
    typed = known_type(room_type, ontology)
    if nameable_only and judge_completeness:
        presence = completeness_presence(seen, room, ontology, typed, classes, omega, nameable, seen_share)
    else:
        post = room_type_posterior(
            list(seen), ontology, classes, room_type, omega=omega, bounds=room.bounds, seen_share=seen_share,
            nameable=nameable,
        )  # fmt: skip
        reach = nameable * omega  # [R, C] P(present and nameable | type)
        # P(there and not seen): a nameable one missed, or (every instance) one the labeller cannot name
        unseen = reach * (1.0 - seen_share) if nameable_only else omega * (1.0 - seen_share * nameable)
        presence = post @ (unseen / (1.0 - seen_share * reach))  # [C] P(there, unseen | not seen)
    for j, name in enumerate(classes):
        if name in seen:
            presence[j] = another_probability(REPEATS.get(name, 0.0), seen_share)
    if calibrated and nameable_only and judge_completeness:
        return calibrate(presence, typed=typed is not None)
    return np.asarray(presence, np.float64)


def completeness_presence(
    seen: set[str],
    room: Room,
    ontology: OntologyLike,
    room_type: str | None,
    classes: Sequence[str],
    omega: NDArray[np.float64],
    nameable: NDArray[np.float64],
    seen_share: float,
) -> NDArray[np.float64]:
    """Raw P(a nameable instance is in the room, unseen | not seen) ``[C]``: ``completeness.hidden_presence``
    with the types' frequencies (``completeness.room_frequencies``, Omega's row where they lack one), for
    the ontology's ``room_type`` alone, or (None) every type weighted by home frequency and the room's box."""
    rooms = list(ontology.rooms)
    frequency = room_frequencies(rooms, classes, omega)  # [R, C]
    if room_type is not None:
        frequency, log_prior = frequency[[rooms.index(room_type)]], np.zeros(1)
    else:
        log_prior = np.log(room_type_prior(rooms)) + geometry_log_likelihood(room.bounds, rooms)
    repeats = np.array([REPEATS.get(name, 0.0) for name in classes])
    shown = np.array([name in seen for name in classes])
    return hidden_presence(shown, nameable * frequency, miss_probability(repeats, seen_share), log_prior)


def presence_table(scene: SceneGraph, ontology: OntologyLike, classes: Sequence[str] = CLASSES) -> NDArray[np.float64]:
    """P(at least one unseen instance of each class is in the room | what the room shows) ``[rooms, C]``,
    counting every instance, named by the scene's labeller or not (``unseen_presence`` with
    ``nameable_only=False``: where a robot should look; the building search's room evidence). The labeller's
    vocabulary is judged from the whole building's labels."""
    omega = aligned_matrix(ontology, classes)
    coco = coco_labelled_probability(o.raw_label or o.label for room in scene.rooms for o in room.objects)
    rows = [unseen_presence(room, ontology, classes, True, omega, coco, nameable_only=False) for room in scene.rooms]
    return np.array(rows, np.float64).reshape(len(scene.rooms), len(classes))


def known_type(room_type: str | None, ontology: OntologyLike) -> str | None:
    """The ontology's room type for a given ``room_type`` (the posterior is then one-hot), or None when it
    is not given or the ontology does not know it (the posterior is inferred)."""
    mapped = map_room_type(room_type) if room_type else None
    return mapped if mapped is not None and mapped in ontology.rooms else None


def propose_room(
    room: Room,
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    min_probability: float = PROPOSAL_PROBABILITY,
    max_per_room: int = MAX_PROPOSALS,
    use_room_type: bool = True,
    omega: NDArray[np.float64] | None = None,
    coco_probability: float | None = None,
    seen_share: float = SEEN_SHARE,
) -> tuple[BlindNode, ...]:
    """Blind nodes (unplaced, with ``probability``) proposed for one room; see ``propose_blind_nodes``
    (``omega``: as for ``room_type_posterior``; ``coco_probability``: P(the scene is labelled with
    COCO names), by default ``labels.coco_labelled_probability`` of the room's own labels)."""
    counts = Counter(c for o in room.objects if (c := map_label(o.label)) is not None)
    blinded: Counter[str] = Counter()
    for b in room.blind:
        if (c := map_label(b.label)) is not None:
            blinded[c] += b.count
    common = (room, ontology, classes, use_room_type, omega, coco_probability, seen_share)
    expected = unseen_presence(*common, calibrated=False, judge_completeness=False)  # chooses and ranks
    stated = unseen_presence(*common)  # the calibrated probability each proposal states
    expectation = {name: float(expected[j]) for j, name in enumerate(classes)}
    missing: dict[str, int] = {}
    for name in classes:
        wanted = name not in NOT_PROPOSED and not blinded.get(name) and expectation[name] >= min_probability
        if wanted and (name not in counts or name in REPEATS):
            missing[name] = 1
    for (anchor, companion), per_anchor in COMPANIONS.items():
        if counts.get(anchor) and companion in classes and companion not in NOT_PROPOSED:
            short = per_anchor * counts[anchor] - counts.get(companion, 0) - blinded.get(companion, 0)
            if short > 0 and (companion in counts or expectation[companion] >= min_probability):
                missing[companion] = max(missing.get(companion, 0), short)
    ranked = sorted(missing, key=lambda name: (-expectation[name], name))[:max_per_room]
    index = {name: j for j, name in enumerate(classes)}
    return tuple(BlindNode(label=n, count=missing[n], probability=float(stated[index[n]])) for n in ranked)


def another_probability(repeat_share: float, seen_share: float = SEEN_SHARE) -> float:
    """P(one more object of a class is there, unseen | one seen), for a class of which a room with one
    holds two with probability ``repeat_share`` (``REPEATS``) and each is seen with ``seen_share``:
    ``2 r (1 - s) / (2 r (1 - s) + 1 - r)``."""
    more = 2.0 * repeat_share * (1.0 - seen_share)
    return more / (more + 1.0 - repeat_share) if more > 0.0 else 0.0


def propose_blind_nodes(
    scene: SceneGraph,
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    min_probability: float = PROPOSAL_PROBABILITY,
    max_per_room: int = MAX_PROPOSALS,
    use_room_type: bool = True,
) -> SceneGraph:
    """A BSG from a plain 3D scene graph: every room gains proposed blind nodes (appended after any it has).

    Rule per room (``docs/composition.md`` section 3): the room-type posterior
    (``room_type_posterior``: the room's ``type`` when ``use_room_type`` and the ontology knows it,
    else home frequencies, the room's box, the classes seen and those not seen) gives each class not
    seen the probability ``p_c`` that one is there, missed (``SEEN_SHARE`` of the objects taken as
    seen); classes no COCO name maps to are weighted by the chance that the scene's labeller is not
    a COCO one (``labels.coco_labelled_probability`` of every object label of the scene). Proposed:
    every such class with ``p_c >= min_probability`` (count 1), one more of a seen class that comes
    in sets (``another_probability`` of its ``REPEATS`` share), and companions seen fewer times than
    ``COMPANIONS`` expects (count = the shortfall); the ``max_per_room`` most probable. The rule reads
    ``p_c`` raw, the labeller taken as complete (what the room's type leads one to expect); each
    proposal states as ``probability`` the calibrated ``unseen_presence`` (with the labeller's
    completeness judged from the room: possibly below ``min_probability`` where the room shows little of
    what its type holds). Classes the room already has as blind nodes are not proposed; doors and
    windows never are.
    """
    omega = aligned_matrix(ontology, classes)  # once for all rooms
    coco = coco_labelled_probability(o.raw_label or o.label for room in scene.rooms for o in room.objects)
    rooms = tuple(
        replace(
            room,
            blind=room.blind
            + propose_room(
                room, ontology, classes, min_probability, max_per_room, use_room_type, omega, coco_probability=coco
            ),
        )
        for room in scene.rooms
    )
    return replace(scene, rooms=rooms)


def count_placed(scene: SceneGraph) -> tuple[int, int]:
    """(placed, unplaced) blind-node instances of a scene."""
    placed = sum(1 for room in scene.rooms for b in room.blind if b.position is not None)
    unplaced = sum(b.count for room in scene.rooms for b in room.blind if b.position is None)
    return placed, unplaced
