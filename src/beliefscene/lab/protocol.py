"""The hiding protocol of the presence experiments: a third of a building's objects hidden, the rest seen.

Shared by ``beliefscene lab calibrate-presence`` (procedural validation buildings) and the reports of
``scripts/`` that measure presence claims and proposals on the real buildings, so a claim is fitted and
judged on the same split.
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Iterator, Sequence

from beliefscene.composition.proposals import NOT_PROPOSED
from beliefscene.core.scene import ObjectNode, Room, SceneGraph


def hidden_split(scene: SceneGraph, rng: random.Random) -> list[tuple[list[str], set[str]]]:
    """Per room: (visible classes, hidden classes) after hiding a third (rounded up) of the building's
    objects whose label maps to a class; doors and windows (``NOT_PROPOSED``) never count as hidden."""
    mapped = [(k, i) for k, room in enumerate(scene.rooms) for i, o in enumerate(room.objects) if o.class_name]
    hide = set(rng.sample(mapped, -(-len(mapped) // 3)))
    out = []
    for k, room in enumerate(scene.rooms):
        visible, hidden = [], set()
        for i, obj in enumerate(room.objects):
            name = obj.class_name
            if name is None:
                continue
            if (k, i) in hide:
                hidden.add(name)
            else:
                visible.append(name)
        out.append((visible, hidden - set(NOT_PROPOSED)))
    return out


def visible_objects(room: Room, visible: Sequence[str]) -> Iterator[ObjectNode]:
    """The room's objects whose class is among ``visible`` (as many of each as are visible)."""
    left = Counter(visible)
    for obj in room.objects:
        name = obj.class_name
        if name is not None and left[name] > 0:
            left[name] -= 1
            yield obj
