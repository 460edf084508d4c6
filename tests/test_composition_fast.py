"""The fast paths of search plans and placement (issue 11) give exactly what the straightforward
computation gives: the same plan scores, placements, candidates and maps, on hand-made and model scenes.

The reference functions below are the straightforward versions the fast ones replaced: a plan per map,
box sums by fancy indexing, all its steps."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from beliefscene.composition.compose import compose_scene, place_blind_nodes
from beliefscene.composition.plans import HALF_SIZES, STRICT_FRACTION, plan_scores
from beliefscene.composition.presence import aligned_matrix
from beliefscene.composition.proposals import propose_blind_nodes, propose_room
from beliefscene.composition.support import judge
from beliefscene.core.labels import CLASS_INDEX, CLASSES, OTHER, coco_labelled_probability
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
def test_compose_scene_equals_room_by_room_placement(seed: int) -> None:
    """The plans of all rooms in one call place every room as placing it alone does; every placed node
    holds every check of its support rule."""
    scene, heatmaps, search = _random_scene(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        completed = compose_scene(scene, heatmaps, search=search)
        for r, room in enumerate(scene.rooms):
            assert completed.rooms[r] == place_blind_nodes(room, heatmaps[r], search=search[r])
    for room in completed.rooms:
        for node in room.blind:
            if node.position is not None:
                assert all(judge(room, node, room.blind)[1].values()), (room.id, node)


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
