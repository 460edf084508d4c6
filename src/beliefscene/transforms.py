"""Scene-graph transforms (return new graphs, never mutate): augmentation and blinding.

These are the scene-level forms of what the dataset builder does on arrays (``heatmaps`` /
``dataset``): ``augment`` deletes floor(25 %) of each room's objects, ``blind`` turns random objects
into blind nodes, turning a full 3D scene graph into a Belief Scene Graph with known answers.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import replace

import numpy as np

from beliefscene.heatmaps import REMOVED_FRACTION, removed_count
from beliefscene.labels import map_label
from beliefscene.scene import BlindNode, ObjectNode, SceneGraph

MAX_BLIND_FRACTION = 0.35


def augment(scene: SceneGraph, rng: np.random.Generator, fraction: float = REMOVED_FRACTION) -> SceneGraph:
    """A copy of ``scene`` with floor(``fraction`` * n) random objects deleted from each room."""
    rooms = []
    for room in scene.rooms:
        k = removed_count(len(room.objects), fraction)
        drop = set(rng.choice(len(room.objects), size=k, replace=False).tolist()) if k else set()
        rooms.append(replace(room, objects=tuple(o for i, o in enumerate(room.objects) if i not in drop)))
    return replace(scene, rooms=tuple(rooms))


def blind(
    scene: SceneGraph, rng: np.random.Generator, max_fraction: float = MAX_BLIND_FRACTION
) -> tuple[SceneGraph, dict[str, tuple[ObjectNode, ...]]]:
    """Hide 1..ceil(``max_fraction`` * n) objects of known class per room as blind nodes (label, count).

    Returns the Belief Scene Graph and, per room id, the hidden objects (the answers).
    """
    rooms, hidden = [], {}
    for room in scene.rooms:
        known = [i for i, o in enumerate(room.objects) if map_label(o.label) is not None]
        if not known:
            rooms.append(room)
            continue
        count = int(rng.integers(1, max(1, math.ceil(max_fraction * len(known))) + 1))
        chosen = set(rng.choice(known, size=count, replace=False).tolist())
        gone = tuple(o for i, o in enumerate(room.objects) if i in chosen)
        labels = Counter(map_label(o.label) for o in gone)
        blind_nodes = tuple(BlindNode(label=str(label), count=n) for label, n in sorted(labels.items()))
        kept = tuple(o for i, o in enumerate(room.objects) if i not in chosen)
        rooms.append(replace(room, objects=kept, blind=room.blind + blind_nodes))
        hidden[room.id] = gone
    return replace(scene, rooms=tuple(rooms)), hidden
