"""Domain randomisation: procedural buildings made as varied, and annotated as sparsely, as real ones.

Procedural rooms are more regular than scanned ones: furniture stands against walls, rooms are the
boxes the planner drew, every object of every class is annotated. Real scene graphs (Gibson 3D
Scene Graph, Matterport3D) annotate a few objects per room from a partial label set, place sofas,
tables and appliances away from walls, group books, chairs and plants, and give each room the
axis-aligned box of an irregular shape. ``randomise`` turns a procedural building into one that
looks like that, drawing everything from one generator (same seed, same result):

1. clusters: objects of classes that come several to a room (ProcTHOR's ``multiplePerRoom`` flag:
   books, chairs, plants, ...) gain 1-3 neighbours of the same class in a row;
2. free-standing furniture: floor objects (everything not fixed to a wall: ``core.classes.FIXED_TO_WALL``) are
   moved part of the way to a random point of the room's middle, with a random yaw;
3. jitter of every position and size;
4. annotation like a real scene graph: each building observes a random subset of the classes, each
   room keeps a random handful of its objects;
5. the room frame: random mirror images and transposition of each room;
6. irregular rooms: the box of some rooms grows on one or two sides (a corridor or a neighbour's
   alcove inside the bounding box of an L-shaped room);
7. partial exploration: some buildings keep a single room (a robot that has seen one room so far).

The flags come from ``procthor/databases/placement-annotations.json`` (allenai/procthor, Apache-2.0);
the rates are round numbers, chosen as plausible, not fitted to any real building.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from beliefscene.core.classes import FIXED_TO_WALL
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph

CLUSTERED = frozenset({"book", "chair", "plant", "picture", "lamp", "stool", "cushion", "vase", "towel"})
"""Classes of which a room often holds several side by side (ProcTHOR ``multiplePerRoom``, small ones)."""


@dataclass(frozen=True)
class Realism:
    """Rates of the randomisation (probabilities per building, room or object; lengths in metres)."""

    cluster: float = 0.4  # share of clustered-class objects that gain 1-3 neighbours
    free_standing: float = 0.35  # share of floor objects moved towards the room's middle
    jitter_m: float = 0.1  # standard deviation of the XY position noise
    size_jitter: float = 0.15  # standard deviation of the log size factor
    sparse_annotation: float = 0.7  # share of buildings annotated like a real scene graph
    class_keep: tuple[float, float] = (0.35, 1.0)  # such a building observes each class with p ~ U(a, b)
    objects_per_room: float = 3.0  # such a room keeps 1 + Poisson(this) of its objects
    extend_room: float = 0.4  # share of rooms whose box grows on one or two sides
    extend_max: float = 0.6  # by at most this fraction of the room's extent per side
    single_room: float = 0.1  # share of buildings cut down to one random room


DEFAULT_REALISM = Realism()


def randomise(scene: SceneGraph, rng: np.random.Generator, realism: Realism = DEFAULT_REALISM) -> SceneGraph:
    """A randomised copy of a procedural building (the input is not changed); see the module docstring."""
    sparse = rng.random() < realism.sparse_annotation
    keep_rate = rng.uniform(*realism.class_keep)
    labels = sorted({o.label for room in scene.rooms for o in room.objects})
    observed = {label for label in labels if not sparse or rng.random() < keep_rate}
    rooms = tuple(_randomise_room(room, rng, realism, observed if sparse else None) for room in scene.rooms)
    edges = scene.edges
    if len(rooms) > 1 and rng.random() < realism.single_room:
        rooms, edges = (rooms[int(rng.integers(len(rooms)))],), ()
    meta = {**scene.meta, "realism": True, "sparse_annotation": sparse}
    return replace(scene, rooms=rooms, edges=edges, meta=meta)


def _randomise_room(room: Room, rng: np.random.Generator, realism: Realism, observed: set[str] | None) -> Room:
    objects = _clusters(room, rng, realism.cluster)
    objects = [_moved(room, o, rng, realism) for o in objects]
    if observed is not None:
        objects = [o for o in objects if o.label in observed]
        keep = 1 + int(rng.poisson(realism.objects_per_room))
        if len(objects) > keep:
            chosen = np.sort(rng.choice(len(objects), size=keep, replace=False))
            objects = [objects[i] for i in chosen]
    out = replace(room, objects=tuple(objects))
    out = _reframed(out, rng)
    if rng.random() < realism.extend_room:
        out = _extended(out, rng, realism.extend_max)
    return out


def _inside(room: Room, x: float, y: float, margin: float = 0.05) -> tuple[float, float]:
    lo, hi = room.bounds.min, room.bounds.max
    mx = min(margin, (hi[0] - lo[0]) / 2)
    my = min(margin, (hi[1] - lo[1]) / 2)
    return float(np.clip(x, lo[0] + mx, hi[0] - mx)), float(np.clip(y, lo[1] + my, hi[1] - my))


def _clusters(room: Room, rng: np.random.Generator, rate: float) -> list[ObjectNode]:
    """The room's objects plus, for some clustered-class objects, 1-3 copies in a row beside them."""
    out: list[ObjectNode] = []
    for obj in room.objects:
        out.append(obj)
        if obj.label not in CLUSTERED or rng.random() >= rate:
            continue
        w, d = (obj.size[0], obj.size[1]) if obj.size is not None else (0.3, 0.3)
        along_width = rng.random() < 0.5
        angle = obj.yaw if along_width else obj.yaw + math.pi / 2
        step = (w if along_width else d) * rng.uniform(1.0, 1.5) + 0.05
        direction = 1.0 if rng.random() < 0.5 else -1.0
        for k in range(1, int(rng.integers(1, 4)) + 1):
            x = obj.position[0] + direction * k * step * math.cos(angle)
            y = obj.position[1] + direction * k * step * math.sin(angle)
            x, y = _inside(room, x, y)
            out.append(replace(obj, id=f"{obj.id}c{k}", position=(x, y, obj.position[2])))
    return out


def _moved(room: Room, obj: ObjectNode, rng: np.random.Generator, realism: Realism) -> ObjectNode:
    """Free-standing move (floor objects), then position, size and yaw jitter."""
    x, y, z = obj.position
    yaw = obj.yaw
    lo, hi = room.bounds.min, room.bounds.max
    if obj.label not in FIXED_TO_WALL and rng.random() < realism.free_standing:
        tx = rng.uniform(lo[0] + 0.2 * (hi[0] - lo[0]), hi[0] - 0.2 * (hi[0] - lo[0]))
        ty = rng.uniform(lo[1] + 0.2 * (hi[1] - lo[1]), hi[1] - 0.2 * (hi[1] - lo[1]))
        t = rng.uniform(0.3, 1.0)
        x, y = x + t * (tx - x), y + t * (ty - y)
        yaw = float(rng.uniform(0, 2 * math.pi)) if rng.random() < 0.5 else yaw
    x, y = _inside(room, x + rng.normal(0, realism.jitter_m), y + rng.normal(0, realism.jitter_m))
    size = obj.size
    if size is not None:
        scale = np.exp(rng.normal(0, realism.size_jitter, 2))
        size = (float(size[0] * scale[0]), float(size[1] * scale[1]), size[2])
    return replace(obj, position=(x, y, z), size=size, yaw=yaw)


def _reframed(room: Room, rng: np.random.Generator) -> Room:
    """The room mirrored in x and/or y and/or transposed (x <-> y) about its minimum corner."""
    flip_x, flip_y, transpose = (bool(v) for v in rng.random(3) < 0.5)
    (x0, y0, z0), (x1, y1, z1) = room.bounds.min, room.bounds.max
    objects = []
    for obj in room.objects:
        u, v = obj.position[0] - x0, obj.position[1] - y0
        yaw = obj.yaw
        if flip_x:
            u, yaw = (x1 - x0) - u, -yaw
        if flip_y:
            v, yaw = (y1 - y0) - v, -yaw
        if transpose:
            u, v, yaw = v, u, math.pi / 2 - yaw
        objects.append(replace(obj, position=(x0 + u, y0 + v, obj.position[2]), yaw=float(yaw % (2 * math.pi))))
    if transpose:
        x1, y1 = x0 + (y1 - y0), y0 + (x1 - x0)
    return replace(room, bounds=Bounds((x0, y0, z0), (x1, y1, z1)), objects=tuple(objects), polygon=None)


def _extended(room: Room, rng: np.random.Generator, most: float) -> Room:
    """The room's box grown on one or two random sides by up to ``most`` of its extent."""
    lo, hi = list(room.bounds.min), list(room.bounds.max)
    sides = rng.choice(4, size=int(rng.integers(1, 3)), replace=False)
    for side in sides:
        axis = int(side) % 2
        grow = rng.uniform(0.1, most) * (hi[axis] - lo[axis])
        if side < 2:
            lo[axis] -= grow
        else:
            hi[axis] += grow
    return replace(room, bounds=Bounds((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2])))
