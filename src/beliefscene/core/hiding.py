"""Blinding: which objects a Belief Scene Graph sample hides (``docs/design.md`` section 4).

``choose_hidden`` is the one hiding rule. The dataset builder applies it to the arrays of a building
(``dataset.draw_hidden``); ``blind`` applies it to a scene graph (returning a new graph, never
changing its input), turning a full 3D scene graph into a Belief Scene Graph with known answers.
With the same random generator both hide the same objects.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.scene import BlindNode, ObjectNode, SceneGraph

MAX_HIDDEN_FRACTION = 0.35
"""A sample hides between 1 and ceil(35 %) of each room's objects of a known class."""
SINGLE_OBJECT_HIDDEN = 0.5
"""A room with one object of a known class hides it with this probability (else its input is always empty)."""


def choose_hidden(
    num_objects: int, rng: np.random.Generator, max_fraction: float = MAX_HIDDEN_FRACTION
) -> NDArray[np.int64]:
    """The hiding rule: sorted positions, among a room's ``num_objects`` objects of a known class, of
    those a BSG sample hides. 1 to ceil(``max_fraction`` * n) of them, the number and the objects
    uniform; none in an empty room, and in a one-object room its object with p = ``SINGLE_OBJECT_HIDDEN``."""
    if num_objects == 0 or (num_objects == 1 and rng.random() < 1 - SINGLE_OBJECT_HIDDEN):
        return np.zeros(0, np.int64)
    count = int(rng.integers(1, max(1, math.ceil(max_fraction * num_objects)) + 1))
    return np.sort(rng.choice(num_objects, size=count, replace=False)).astype(np.int64)


def blind(
    scene: SceneGraph, rng: np.random.Generator, max_fraction: float = MAX_HIDDEN_FRACTION
) -> tuple[SceneGraph, dict[str, tuple[ObjectNode, ...]]]:
    """Hide objects of known class in each room as blind nodes (label, count), by ``choose_hidden``.

    Returns the Belief Scene Graph and, per room id with hidden objects, the hidden objects (the answers).
    """
    rooms, hidden = [], {}
    for room in scene.rooms:
        known = [i for i, o in enumerate(room.objects) if o.class_name is not None]
        chosen = {known[k] for k in choose_hidden(len(known), rng, max_fraction)}
        if not chosen:
            rooms.append(room)
            continue
        gone = tuple(o for i, o in enumerate(room.objects) if i in chosen)
        labels = Counter(o.class_name for o in gone)
        blind_nodes = tuple(BlindNode(label=str(label), count=n) for label, n in sorted(labels.items()))
        kept = tuple(o for i, o in enumerate(room.objects) if i not in chosen)
        rooms.append(replace(room, objects=kept, blind=room.blind + blind_nodes))
        hidden[room.id] = gone
    return replace(scene, rooms=tuple(rooms)), hidden
