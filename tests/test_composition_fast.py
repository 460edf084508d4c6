"""The fast paths of search plans and placement (issue 11) give exactly what the straightforward
computation gives: the same plan scores, placements, candidates and maps, on hand-made and model scenes.

The reference functions below are the straightforward versions the fast ones replaced: a plan per map,
box sums by fancy indexing, all its steps, and a plan per class computed when its first instance is
placed (with the size prior of ``search.half_size_prior``, as placement has it)."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from beliefscene.composition.compose import (
    BESIDE_M,
    BESIDE_SHARE,
    FOOTPRINT_TOLERANCE_M,
    MAX_SUPPORT_TOP_M,
    MIN_DISTANCE_M,
    SIMILAR_FRACTION,
    _pick_cell,
    candidates_at,
    compose_scene,
    inside_mask,
    object_masks,
    place_blind_nodes,
    placement_height,
)
from beliefscene.composition.plans import HALF_SIZES, STRICT_FRACTION, half_size_prior, plan_scores
from beliefscene.composition.presence import aligned_matrix
from beliefscene.composition.proposals import propose_blind_nodes, propose_room
from beliefscene.composition.room_layout import EMPTY, layout
from beliefscene.core.classes import OPENINGS, OTHER_CLASSES, SUPPORT_CLASSES, TABLETOP_HALF_HEIGHT_M, WALL_MOUNTED
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.labels import CLASS_INDEX, CLASSES, OTHER, coco_labelled_probability, map_label
from beliefscene.core.scene import BlindNode, Bounds, ObjectNode, Room, SceneGraph
from beliefscene.ontology import Ontology, default_ontology
from scenes import house


def _box_sums_reference(p: np.ndarray, halves: np.ndarray) -> np.ndarray:
    m, k, s, _ = p.shape
    prefix = np.zeros((m, k, s + 1, s + 1))
    prefix[:, :, 1:, 1:] = p.cumsum(2).cumsum(3)
    idx = np.arange(s)
    lo = np.clip(idx[None, :] - halves[:, None], 0, s)
    hi = np.clip(idx[None, :] + halves[:, None] + 1, 0, s)
    kk = np.arange(k)[:, None, None]
    rows_hi, rows_lo = hi[:, :, None], lo[:, :, None]
    cols_hi, cols_lo = hi[:, None, :], lo[:, None, :]
    return (
        prefix[:, kk, rows_hi, cols_hi]
        - prefix[:, kk, rows_lo, cols_hi]
        - prefix[:, kk, rows_hi, cols_lo]
        + prefix[:, kk, rows_lo, cols_lo]
    )


def plan_scores_reference(
    distribution: np.ndarray, strict_fraction: float = STRICT_FRACTION, size_prior: np.ndarray | None = None
) -> np.ndarray:
    q = np.clip(np.asarray(distribution, np.float64), 0.0, None)
    m, s, _ = q.shape
    n = s * s
    mass = q.reshape(m, n).sum(1)[:, None, None]
    q = np.where(mass > 0, q / np.where(mass > 0, mass, 1.0), 1.0 / n)
    halves = HALF_SIZES
    sizes = np.full((m, len(halves)), 1.0 / len(halves)) if size_prior is None else size_prior
    p = q[:, None] * sizes[:, :, None, None]
    scores = np.zeros((m, n))
    visited = np.zeros((m, n), bool)
    rows, cols = np.divmod(np.arange(n), s)
    tie_break = 1e-9 * q.reshape(m, n)
    for step in range(int(np.ceil(strict_fraction * n))):
        found = _box_sums_reference(p, halves).sum(1).reshape(m, n) + tie_break
        found[visited] = -np.inf
        cell = found.argmax(1)
        visited[np.arange(m), cell] = True
        scores[np.arange(m), cell] = n - step
        r, c = rows[cell], cols[cell]
        near_r = np.abs(rows[None, None, :] - r[:, None, None]) <= halves[None, :, None]
        near_c = np.abs(cols[None, None, :] - c[:, None, None]) <= halves[None, :, None]
        p = np.where((near_r & near_c).reshape(m, len(halves), s, s), 0.0, p)
        total = p.reshape(m, -1).sum(1)
        p = p / np.where(total > 0, total, 1.0)[:, None, None, None]
    return scores.reshape(m, s, s)


def plan_cells_reference(
    distribution: np.ndarray, inside: np.ndarray, size_prior: np.ndarray, k: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    q = np.where(inside, np.clip(np.asarray(distribution, np.float64), 0.0, None), 0.0)
    total = q.sum()
    q = q / total if total > 0 else inside / inside.sum()
    scores = plan_scores_reference(q[None], size_prior=size_prior[None])[0].ravel()
    order = np.argsort(-scores, kind="stable")[: min(k, int(inside.sum()))]
    return order, q.ravel()[order]


def _inside_reference(point: tuple[float, float], obj: ObjectNode) -> bool:
    """Whether an XY point lies inside an object's oriented footprint (``FOOTPRINT_TOLERANCE_M`` allowed)."""
    assert obj.size is not None
    x, y = point[0] - obj.position[0], point[1] - obj.position[1]
    u, v = math.cos(obj.yaw) * x + math.sin(obj.yaw) * y, -math.sin(obj.yaw) * x + math.cos(obj.yaw) * y
    return (
        abs(u) <= abs(obj.size[0]) / 2 + FOOTPRINT_TOLERANCE_M
        and abs(v) <= abs(obj.size[1]) / 2 + FOOTPRINT_TOLERANCE_M
    )


def _covers_reference(room: Room, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """``[n, S, S]`` cells whose centre is inside each sized object's footprint, cell by cell."""
    out = np.zeros((len(room.objects), len(ys), len(xs)), bool)
    for k, obj in enumerate(room.objects):
        for row, y in enumerate(ys):
            for col, x in enumerate(xs):
                out[k, row, col] = obj.size is not None and _inside_reference((float(x), float(y)), obj)
    return out


def _blocks_reference(obj: ObjectNode, label: str | None, floor: float) -> bool:
    """Whether a blind node of class ``label`` may not stand inside ``obj``: every object of a class but doors
    and windows, apart from a support low enough for a table-top node to stand on."""
    c = map_label(obj.label)
    if obj.size is None or c is None or c in OPENINGS:
        return False
    low = obj.position[2] + obj.size[2] / 2 - floor <= MAX_SUPPORT_TOP_M
    return not (label in TABLETOP_HALF_HEIGHT_M and c in SUPPORT_CLASSES and low)


def place_reference(room: Room, heatmaps: np.ndarray, search: np.ndarray | None) -> Room:
    """The placement loop as it was: a plan per class, computed when its first instance is placed; the cells
    inside blocking objects found cell by cell."""
    size = heatmaps.shape[-1]
    index = {name: i for i, name in enumerate(CLASSES)}
    masks = object_masks(room, size)
    occupied = np.asarray(masks.any(axis=0) if len(masks) else np.zeros((size, size)), bool)
    floor = room.bounds.min[2]
    blocking = [k for k, o in enumerate(room.objects)  # what a table-top object cannot stand on
                if not (map_label(o.label) in SUPPORT_CLASSES and o.size is not None
                        and o.position[2] + o.size[2] / 2 - floor <= MAX_SUPPORT_TOP_M)]  # fmt: skip
    occupied_tabletop = np.asarray(masks[blocking].any(axis=0) if blocking else np.zeros((size, size)), bool)
    sofa_like = [k for k in blocking if map_label(room.objects[k].label) not in WALL_MOUNTED]
    furniture = np.asarray(masks[sofa_like].any(axis=0) if sofa_like else np.zeros((size, size)), bool)
    inside = inside_mask(room, size)
    room_layout = layout(heatmaps)
    xs, ys = cell_centres(room.bounds, size)
    px, py = np.meshgrid(xs, ys)
    covers = _covers_reference(room, xs, ys)
    taken = np.zeros((size, size), bool)
    for node in room.blind:
        if node.cell is not None:
            taken[node.cell] = True
    placed_at: dict[int, list[tuple[int, int]]] = {}
    plans: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    out = []
    for node in room.blind:
        label = map_label(node.label)
        if node.position is not None:
            out.append(node)
            continue
        others = [index[name] for name in OTHER_CLASSES if name in index] if node.label == OTHER else []
        if (label is None or label not in index) and not others:
            out.append(node)
            continue
        maps = heatmaps if search is None else search
        c = index[label] if label is not None and label in index else EMPTY
        scores = np.asarray(maps[c] if c != EMPTY else np.mean(maps[others], axis=0), np.float64)
        open_space = (room_layout == c) | (room_layout == EMPTY)
        allowed = inside.copy()
        for k, obj in enumerate(room.objects):
            if _blocks_reference(obj, label, floor):
                allowed &= ~covers[k]
        if not allowed.any():
            out.append(node)
            continue
        for _ in range(max(1, node.count)):
            near = np.zeros((size, size), bool)
            for r, q in placed_at.get(c, []):
                near |= np.hypot(px - px[r, q], py - py[r, q]) < MIN_DISTANCE_M - 1e-9
            eligible = inside & ~taken & ~near
            if not eligible.any():
                eligible = inside & ~taken
            if not eligible.any():
                eligible = inside.copy()
            blocked = occupied_tabletop if label in TABLETOP_HALF_HEIGHT_M else occupied
            cell = _pick_cell(scores, eligible, blocked, open_space, SIMILAR_FRACTION)
            if furniture[cell] or not allowed[cell]:
                beside = eligible & allowed & ~blocked & (np.hypot(px - px[cell], py - py[cell]) <= BESIDE_M + 1e-9)
                beside &= scores >= BESIDE_SHARE * scores[cell]
                if beside.any():
                    cell = _pick_cell(scores, beside, blocked, open_space, SIMILAR_FRACTION)
            if not allowed[cell]:
                free = allowed & ~taken & ~near
                if not free.any():
                    free = allowed & ~taken
                if not free.any():
                    free = allowed.copy()
                order = sorted(
                    zip(*np.nonzero(free), strict=True),
                    key=lambda rc: (round(math.hypot(px[rc] - px[cell], py[rc] - py[cell]), 9), -scores[rc], rc),
                )
                cell = (int(order[0][0]), int(order[0][1]))
            taken[cell] = True
            placed_at.setdefault(c, []).append(cell)
            z = placement_height(room, label or OTHER, cell, covers)
            if c not in plans:
                extents = np.array([np.subtract(room.bounds.max[:2], room.bounds.min[:2])])
                prior = half_size_prior([CLASSES[c] if c != EMPTY else OTHER], extents, size)[0]
                plans[c] = plan_cells_reference(scores, inside, prior)
            position = (float(xs[cell[1]]), float(ys[cell[0]]), z)
            out.append(
                replace(node, count=1, position=position, cell=cell, candidates=candidates_at(plans[c], xs, ys, z))
            )
    return replace(room, blind=tuple(out))


def compose_reference(scene: SceneGraph, heatmaps: np.ndarray, search: np.ndarray | None) -> SceneGraph:
    rooms = tuple(place_reference(room, heatmaps[r], None if search is None else search[r])
                  for r, room in enumerate(scene.rooms))  # fmt: skip
    return replace(scene, rooms=rooms)


def _ties(m: int, s: int) -> np.ndarray:
    """Maps full of exact ties: uniform, all zero (uniform after normalisation), symmetric blocks."""
    out = np.zeros((m, s, s))
    out[0] = 1.0
    if m > 2:
        out[2, : s // 2, : s // 2] = 1.0
        out[2, s // 2 :, s // 2 :] = 1.0
    for i in range(3, m):
        out[i, i % s, :] = 0.5
        out[i, :, (2 * i) % s] = 0.5
    return out


@pytest.mark.parametrize("s", [4, 8, 16])
def test_plan_scores_equal_the_straightforward_plans_exactly(s: int) -> None:
    rng = np.random.default_rng(s)
    maps = [rng.random((7, s, s)), rng.random((5, s, s)) ** 12, (rng.random((4, s, s)) > 0.9) * 1.0,
            rng.random((6, s, s)).astype(np.float32), _ties(6, s), rng.normal(size=(3, s, s))]  # fmt: skip
    for q in maps:
        assert np.array_equal(plan_scores(q), plan_scores_reference(q))
        assert np.array_equal(plan_scores(q, 0.6), plan_scores_reference(q, 0.6))
        prior = rng.dirichlet(np.ones(len(HALF_SIZES)), len(q))
        assert np.array_equal(plan_scores(q, size_prior=prior), plan_scores_reference(q, size_prior=prior))
    together = np.concatenate(maps)
    one_by_one = np.concatenate([plan_scores(q[None]) for q in together])
    assert np.array_equal(plan_scores(together), one_by_one)
    full = plan_scores_reference(together)
    for limit in (0, 1, 8, 100):  # the first cells of a plan are the full plan's first cells
        assert np.array_equal(plan_scores(together, limit=limit), np.where(full > s * s - limit, full, 0.0))


def _random_scene(seed: int, rooms: int = 6, s: int = 16) -> tuple[SceneGraph, np.ndarray, np.ndarray]:
    """Rooms with objects, polygons, repeated, ``other``, unknown and already placed blind nodes."""
    rng = np.random.default_rng(seed)
    labels = ["lamp", "chair", "plant", "book", OTHER, "spaceship", "bed", "fridge", "towel"]
    out = []
    for i in range(rooms):
        x0 = 5.0 * i
        bounds = Bounds((x0, 0.0, 0.0), (x0 + 4.0, 3.5, 2.5))
        objects = tuple(
            ObjectNode(f"o{i}_{j}", str(rng.choice(["table", "bed", "counter", "sofa", "shelf"])),
                       (x0 + float(rng.uniform(0.5, 3.5)), float(rng.uniform(0.5, 3.0)), 0.4), (1.0, 0.6, 0.8))
            for j in range(int(rng.integers(0, 4)))
        )  # fmt: skip
        blind = [BlindNode(str(rng.choice(labels)), int(rng.integers(1, 4))) for _ in range(int(rng.integers(0, 4)))]
        if i == 1:
            blind.append(BlindNode("lamp", 1, position=(x0 + 1.0, 1.0, 0.8), cell=(4, 4)))
        polygon = ((x0, 0.0), (x0 + 4.0, 0.0), (x0 + 4.0, 2.0), (x0 + 2.0, 3.5), (x0, 3.5)) if i % 2 else None
        out.append(Room(f"r{i}", bounds, objects=objects, blind=tuple(blind), polygon=polygon))
    heatmaps = rng.random((rooms, len(CLASSES), s, s)).astype(np.float32) ** 3
    search = rng.random((rooms, len(CLASSES), s, s)).astype(np.float32)
    search[0] = 1.0 / (s * s)  # uniform search maps: ties everywhere
    search[-1, CLASS_INDEX["lamp"]] = 0.0
    return SceneGraph(f"random{seed}", tuple(out)), heatmaps, search


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compose_scene_equals_the_straightforward_placement(seed: int) -> None:
    scene, heatmaps, search = _random_scene(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert compose_scene(scene, heatmaps, search=search) == compose_reference(scene, heatmaps, search)
        assert compose_scene(scene, heatmaps) == compose_reference(scene, heatmaps, None)
        for r, room in enumerate(scene.rooms):  # placing one room alone plans it alone: the same
            assert place_blind_nodes(room, heatmaps[r], search=search[r]) == place_reference(
                room, heatmaps[r], search[r]
            )


def _shifted(room: Room, dx: float, room_id: str) -> Room:
    def move(point: tuple[float, float, float]) -> tuple[float, float, float]:
        return (point[0] + dx, point[1], point[2])

    objects = tuple(replace(o, position=move(o.position)) for o in room.objects)
    return replace(room, id=room_id, bounds=Bounds(move(room.bounds.min), move(room.bounds.max)), objects=objects)


def test_completion_with_the_shipped_model_equals_the_straightforward_placement() -> None:
    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.complete import complete_scene

    rooms = tuple(_shifted(room, 8.0 * k, f"{room.id}_{k}") for k in range(4) for room in house().rooms)
    scene = SceneGraph("houses", rooms)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        completion = complete_scene(scene, load_run(None), propose="always")
    assert sum(len(room.blind) for room in completion.completed.rooms) > 4
    reference = compose_reference(completion.input, completion.heatmaps, completion.search)
    assert completion.completed == reference


def _aligned_matrix_reference(ontology: Ontology, classes: tuple[str, ...]) -> np.ndarray:
    source = {name: j for j, name in enumerate(ontology.classes)}
    out = np.zeros((len(ontology.rooms), len(classes)))
    for j, name in enumerate(classes):
        if name in source:
            out[:, j] = np.asarray(ontology.matrix, np.float64)[:, source[name]]
    return np.clip(out, 0.0, 1.0)


def test_proposals_equal_room_by_room_proposals() -> None:
    ontology = default_ontology()
    classes = (*CLASSES[:20], "unicorn", *CLASSES[20:])
    assert np.array_equal(aligned_matrix(ontology, classes), _aligned_matrix_reference(ontology, classes))
    scene, _, _ = _random_scene(3, rooms=8)
    scene = replace(scene, rooms=(*scene.rooms, *(replace(room, blind=()) for room in scene.rooms), *house().rooms))
    proposed = propose_blind_nodes(scene, ontology)
    coco = coco_labelled_probability(o.raw_label or o.label for room in scene.rooms for o in room.objects)
    assert proposed.rooms == tuple(
        replace(room, blind=room.blind + propose_room(room, ontology, coco_probability=coco)) for room in scene.rooms
    )
    assert any(len(a.blind) > len(b.blind) for a, b in zip(proposed.rooms, scene.rooms, strict=True))
