"""Where the target is: P(target in room r) for every room and, inside each room, search spots with their mass.

Room probabilities come from the presence evidence (``ontology.presence.room_presence``: the claims of
``composition.presence`` from the ontology, the room's type or the posterior of it from what the room
shows and its box, what was not seen, pooled with ProcTHOR's annotations). A single target object is
sought, so the presence probabilities q_r are normalised over the rooms: ``P(in r) = q_r / sum q``.
Inside a room the spots' masses come from the model's search map of the target class, predicted with one
blind node of the class added to every room (the BSG question "where would it be here?"); without a
model, or for the uniform baselines, the mass is spread evenly.
A target outside the classes (``other``) takes the mean of ``OTHER_CLASSES``, as placement does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.compose import inside_mask
from beliefscene.composition.presence import OntologyLike, aligned_matrix
from beliefscene.core.classes import CLASS_SIZE_M, DEFAULT_SIZE_M, OTHER_CLASSES
from beliefscene.core.grid import DEFAULT_GRID
from beliefscene.core.labels import CLASSES, OTHER, map_room_type
from beliefscene.core.scene import BlindNode, SceneGraph
from beliefscene.navigation.planner import RoomBelief
from beliefscene.navigation.spots import room_spots
from beliefscene.ontology.presence import room_presence


class SearchMapPredictor(Protocol):
    """What the beliefs need of ``learning.inference.Predictor``."""

    @property
    def grid(self) -> int: ...

    @property
    def classes(self) -> tuple[str, ...]: ...

    def predict_scene_search(self, scene: SceneGraph, columns: Sequence[int]) -> NDArray[np.float32]: ...


def _columns(target: str, classes: Sequence[str]) -> list[int]:
    """The class columns whose mean stands for ``target`` (its own, or ``OTHER_CLASSES`` for ``other``)."""
    names = [target] if target != OTHER else [name for name in OTHER_CLASSES if name in classes]
    return [list(classes).index(name) for name in names if name in classes]


def presence_probabilities(
    scene: SceneGraph, target: str, ontology: OntologyLike, unobserved: Sequence[str] = ()
) -> NDArray[np.float64]:
    """q_r = P(at least one unseen ``target`` in room r | what the room shows) ``[rooms]``: its column of
    ``room_presence`` (the mean of ``OTHER_CLASSES``' for ``other``; ``unobserved``: rooms not looked into)."""
    return room_presence(scene, ontology, CLASSES, unobserved)[:, _columns(target, CLASSES)].mean(axis=1)


def ontology_probabilities(scene: SceneGraph, target: str, ontology: OntologyLike) -> NDArray[np.float64]:
    """Omega[room type, target] per room ``[rooms]``: the VLFM/L3MVN-style score (no evidence, no distance);
    a room of unknown type takes the mean over the ontology's room types."""
    omega = aligned_matrix(ontology, CLASSES)
    columns = _columns(target, CLASSES)
    rooms = list(ontology.rooms)
    values = []
    for room in scene.rooms:
        kind = map_room_type(room.type) if room.type else None
        row = omega[rooms.index(kind)] if kind in rooms else omega.mean(axis=0)
        values.append(float(np.mean(row[columns])))
    return np.asarray(values, np.float64)


def search_maps(scene: SceneGraph, target: str, predictor: SearchMapPredictor) -> NDArray[np.float64]:
    """The model's search distribution of ``target`` in every room ``[rooms, S, S]`` (each summing to 1 over
    the room's inside cells), predicted with one blind node of the target added to every room."""
    label = target if target in predictor.classes else OTHER
    asked = replace(scene, rooms=tuple(replace(r, blind=(*r.blind, BlindNode(label=label))) for r in scene.rooms))
    maps = predictor.predict_scene_search(asked, _columns(target, predictor.classes)).mean(axis=1, dtype=np.float64)
    for i, room in enumerate(scene.rooms):
        maps[i] = _normalised(maps[i], inside_mask(room, predictor.grid))
    return maps


def half_size(target: str) -> float:
    """Half the smaller side (metres) of the target class's typical footprint (``classes.CLASS_SIZE_M``)."""
    size = CLASS_SIZE_M.get(target, DEFAULT_SIZE_M)
    return min(size[0], size[1]) / 2


def _normalised(values: NDArray[np.float64], inside: NDArray[np.bool_]) -> NDArray[np.float64]:
    masked = np.where(inside, np.clip(values, 0.0, None), 0.0)
    total = masked.sum()
    return masked / total if total > 0 else inside / max(int(inside.sum()), 1)


def room_beliefs(
    scene: SceneGraph,
    room_probability: NDArray[np.floating],
    cell_maps: NDArray[np.floating] | None,
    sensing_radius: float,
    grid: int = DEFAULT_GRID,
    object_half_size: float = 0.0,
) -> list[RoomBelief]:
    """One ``RoomBelief`` per room: ``room_probability`` ``[rooms]`` normalised to sum 1 (all equal when
    all are 0) and spots covering each room, their masses from ``cell_maps`` ``[rooms, S, S]`` (None: even
    over the room's inside cells). Every point of a room is within ``sensing_radius + object_half_size``
    metres of a spot, so an object whose footprint holds a disk of radius ``object_half_size`` is seen."""
    weights = shares(room_probability)
    beliefs = []
    for i, room in enumerate(scene.rooms):
        size = grid if cell_maps is None else int(np.asarray(cell_maps).shape[-1])
        inside = inside_mask(room, size)
        cells = _normalised(np.ones((size, size)), inside) if cell_maps is None else np.asarray(cell_maps[i])
        low, high = room.bounds.min, room.bounds.max
        reach = sensing_radius + object_half_size
        spots, mass = room_spots((low[0], low[1]), (high[0], high[1]), low[2], cells, reach)
        beliefs.append(RoomBelief(room.id, float(weights[i]), spots, mass))
    return beliefs


def shares(probabilities: NDArray[np.floating]) -> NDArray[np.float64]:
    """Non-negative room weights ``[rooms]`` normalised to sum 1 (all equal when all are 0)."""
    weights = np.clip(np.asarray(probabilities, np.float64), 0.0, None)
    total = weights.sum()
    return weights / total if total > 0 else np.full(len(weights), 1.0 / max(len(weights), 1))


def with_shares(beliefs: Sequence[RoomBelief], probabilities: NDArray[np.floating]) -> list[RoomBelief]:
    """The beliefs with room probabilities ``shares(probabilities)``, their spots unchanged."""
    return [replace(belief, probability=float(w)) for belief, w in zip(beliefs, shares(probabilities), strict=True)]


def with_presence(beliefs: Sequence[RoomBelief], presence: NDArray[np.floating]) -> list[RoomBelief]:
    """The beliefs with ``probability`` = each room's presence q_r ``[rooms]`` (not normalised: rooms are
    independent), for ``planner.plan_independent``."""
    q = np.clip(np.asarray(presence, np.float64), 0.0, 1.0)
    return [replace(belief, probability=float(p)) for belief, p in zip(beliefs, q, strict=True)]
