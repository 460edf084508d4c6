"""Presence pooled with ProcTHOR's people-written annotations: the building search's room evidence.

``composition.presence`` claims from the ontology, the room's type (or the posterior of it) and what the
room shows; here those claims are pooled, for the classes ProcTHOR's placement annotations cover, with
the annotations' room weights (``ontology.annotations``), and a label outside the classes (a mug, a
laptop) gets its presence from the annotated object type it names. This part of presence needs the
annotation tables of the ontology layer, so it sits here, above ``composition`` (``tests/test_layout.py``).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.presence import OntologyLike, aligned_matrix, presence_table, room_type_posterior
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import SceneGraph
from beliefscene.ontology.annotations import (
    match_object_type,
    mixed_weights,
    object_table,
    placement_table,
    weight_to_presence,
)


def room_presence(
    scene: SceneGraph, ontology: OntologyLike, classes: Sequence[str] = CLASSES, unobserved: Collection[str] = ()
) -> NDArray[np.float64]:
    """P(at least one unseen instance of each class is in the room | what it shows) ``[rooms, C]``: the proposal
    evidence (``composition.presence.presence_table``: every instance counted, named by the scene's labeller or not)
    pooled with ProcTHOR's people-written room weights (``pooled``) for the classes they cover and the
    room does not show (a class it shows keeps the evidence's "another one" of ``presence.REPEATS``). Rooms of
    ``unobserved`` (ids: not looked into yet, so showing nothing says nothing) claim with ``seen_share`` 0."""
    evidence = presence_table(scene, ontology, classes, set(unobserved))
    names, weights = placement_table()
    covered = [j for j, name in enumerate(classes) if name in names]
    if not covered or not scene.rooms:
        return evidence
    rows = np.stack([weights[names.index(classes[j])] for j in covered])  # [k, 4]
    annotated, hedge = annotated_presence(scene, rows, ontology)  # [rooms, k], [k]
    out = evidence.copy()
    out[:, covered] = pooled(evidence[:, covered], annotated, hedge)
    for i, room in enumerate(scene.rooms):
        shown = {o.class_name for o in room.objects}
        for j in covered:
            if classes[j] in shown:
                out[i, j] = evidence[i, j]
    return out


def pooled(
    evidence: NDArray[np.float64], annotated: NDArray[np.float64], hedge: NDArray[np.float64] | float
) -> NDArray[np.float64]:
    """Two sources' probabilities (same shape) pooled as independent evidence on one prior (Bayes in odds:
    ``odds = odds(evidence) * odds(annotated) / odds(hedge)``, ``hedge`` the annotations' room-blind value,
    broadcast over the last axis). A room type the annotations say nothing about (its value is the hedge)
    keeps the evidence; one they rate above or below the hedge moves it up or down (a microwave's kitchen
    against a bathroom). Values are clipped to [1e-6, 1 - 1e-6] first."""
    low, high = 1e-6, 1.0 - 1e-6

    def odds(p: NDArray[np.float64] | float) -> NDArray[np.float64]:
        clipped = np.clip(np.asarray(p, np.float64), low, high)
        return clipped / (1.0 - clipped)

    combined = odds(evidence) * odds(annotated) / odds(hedge)
    return np.asarray(combined / (1.0 + combined), np.float64)


def annotated_presence(
    scene: SceneGraph, weights: NDArray[np.float64], ontology: OntologyLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(P(present in room r) ``[rooms, ...]``, the room-blind hedge ``[...]``) from ProcTHOR room weights
    ``[..., 4]`` (the order of ``annotations.TABLE_ROOMS``; one object type or several): a room's weight in the
    four annotated room types (other types mixed by ``annotations.ROOM_MIX``; the rest take the hedge, the
    mean over the four) becomes a probability by the weight -> Omega map of the shipped ontology; a room of
    unknown type takes its room-type posterior from what it shows."""
    omega = aligned_matrix(ontology, CLASSES)
    levels, probabilities = weight_to_presence(tuple(ontology.rooms), omega)
    hedge = np.mean(np.interp(weights, levels, probabilities), axis=-1)

    def of_type(room_type: str) -> NDArray[np.float64]:
        weight = mixed_weights(weights, room_type)
        return hedge if weight is None else np.interp(weight, levels, probabilities)

    by_type = np.stack([of_type(t) for t in ontology.rooms])  # [types, ...]
    values = []
    for room in scene.rooms:
        seen = [c for o in room.objects if (c := o.class_name) is not None]
        post = room_type_posterior(seen, ontology, CLASSES, room.type, omega=omega, bounds=room.bounds)
        values.append(np.tensordot(post, by_type, axes=1))
    return np.asarray(values, np.float64), np.asarray(hedge, np.float64)


def outside_presence(scene: SceneGraph, label: str, ontology: OntologyLike) -> NDArray[np.float64] | None:
    """P(a ``label`` outside the classes is in room r) ``[rooms]`` from ProcTHOR's people-written placement
    annotations (``ontology.annotations``: a mug, a laptop, a key chain; the annotated object type its words
    name or the nearest by meaning; ``annotated_presence``), or None when no annotated type fits the label."""
    kind = match_object_type(label)
    if kind is None:
        return None
    return annotated_presence(scene, object_table()[kind], ontology)[0]
