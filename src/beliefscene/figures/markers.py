"""The 3-D markers of a completed Belief Scene Graph, one neutral list that every viewer is drawn from: RViz
(``visualization_msgs/msg/MarkerArray`` in ``beliefscene bag``), Foxglove scene entities (``beliefscene
view``) and the top-down picture ``plot_markers`` (``docs/images/markers.png``). See ``docs/ros2.md``.

Namespaces: ``rooms`` (floor outlines), ``room_labels``, ``objects`` (observed, grey boxes), ``blind``
(placed blind nodes: boxes of the class's typical size in the class colour), ``blind_labels`` (class and
probability), ``heatmap/CLASS`` (one cell list per room: the class's occupancy map as coloured floor
cells), ``plan`` (the search plan: a line strip from the start through its waypoints) and ``unreachable``
(red floor boxes over the rooms the plan cannot reach). Positions in metres, in the graph's frame.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.core.classes import CLASS_SIZE_M, DEFAULT_SIZE_M
from beliefscene.core.completion import Completion
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.scene import Room, Vec3
from beliefscene.figures.floorplan import class_colour

RGBA = tuple[float, float, float, float]
KINDS = ("cube", "cube_list", "line_strip", "text")
HEATMAP_MIN = 0.1
"""Cells below this fraction of the class's highest cell in the building are left out of a heatmap (keeps
the messages small)."""
HEATMAP_ALPHA = 0.6
FLOOR_LIFT_M = 0.02
"""Height of floor markers (heatmap cells, unreachable boxes) above the room's floor."""
DEFAULT_OBJECT_SIZE_M = 0.3
LINE_WIDTH_M = 0.05
PLAN_WIDTH_M = 0.1
TEXT_HEIGHT_M = 0.3
ROOM_COLOUR: RGBA = (0.35, 0.35, 0.4, 1.0)
OBJECT_COLOUR: RGBA = (0.6, 0.6, 0.6, 0.5)
PLAN_COLOUR: RGBA = (1.0, 0.5, 0.0, 1.0)
UNREACHABLE_COLOUR: RGBA = (0.9, 0.1, 0.1, 0.35)
TEXT_COLOUR: RGBA = (1.0, 1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Marker:
    """One marker: ``kind`` (``KINDS``), a unique ``id`` within its namespace ``ns``, its centre
    ``position`` (m) and ``yaw`` (rad about z), ``scale`` (box size, or line width in x, or text height in z;
    m), one ``color`` (RGBA 0-1), and for lists and lines the ``points`` (m) with one colour each
    (``colors``; empty: ``color``); ``text`` for text markers."""

    ns: str
    id: int
    kind: str
    position: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    color: RGBA = (1.0, 1.0, 1.0, 1.0)
    yaw: float = 0.0
    points: tuple[Vec3, ...] = ()
    colors: tuple[RGBA, ...] = ()
    text: str = ""


def _rgba(values: Sequence[float], alpha: float | None = None) -> RGBA:
    return (float(values[0]), float(values[1]), float(values[2]), float(values[3] if alpha is None else alpha))


def _centre(room: Room) -> Vec3:
    (x0, y0, z0), (x1, y1, _) = room.bounds.min, room.bounds.max
    return ((x0 + x1) / 2, (y0 + y1) / 2, z0)


def _room_markers(rooms: Sequence[Room]) -> list[Marker]:
    markers = []
    for i, room in enumerate(rooms):
        (x0, y0, z0), (x1, y1, z1) = room.bounds.min, room.bounds.max
        corners = ((x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z0))
        markers.append(Marker("rooms", i, "line_strip", scale=(LINE_WIDTH_M, 0, 0), color=ROOM_COLOUR, points=corners))
        cx, cy, _ = _centre(room)
        text = f"{room.id} {room.type}" if room.type else room.id
        markers.append(Marker("room_labels", i, "text", (cx, cy, z1), (0, 0, TEXT_HEIGHT_M), TEXT_COLOUR, text=text))
    return markers


def _object_markers(rooms: Sequence[Room]) -> list[Marker]:
    markers: list[Marker] = []
    for room in rooms:
        for obj in room.objects:
            size = obj.size or (DEFAULT_OBJECT_SIZE_M,) * 3
            markers.append(Marker("objects", len(markers), "cube", obj.position, size, OBJECT_COLOUR, obj.yaw))
    return markers


def _blind_markers(rooms: Sequence[Room]) -> list[Marker]:
    markers: list[Marker] = []
    for room in rooms:
        for blind in room.blind:
            if blind.position is None:
                continue
            index = len(markers) // 2
            size = CLASS_SIZE_M.get(blind.label, DEFAULT_SIZE_M)
            colour = _rgba(class_colour(blind.label), 0.8)
            markers.append(Marker("blind", index, "cube", blind.position, size, colour))
            text = blind.label if blind.probability is None else f"{blind.label} {blind.probability:.2f}"
            top = (blind.position[0], blind.position[1], blind.position[2] + size[2] / 2 + TEXT_HEIGHT_M)
            markers.append(Marker("blind_labels", index, "text", top, (0, 0, TEXT_HEIGHT_M), TEXT_COLOUR, text=text))
    return markers


def heatmap_markers(completion: Completion, room_index: int, class_name: str) -> Marker | None:
    """The occupancy map of ``class_name`` in room ``room_index`` as one cell list: the cells of at least
    ``HEATMAP_MIN`` times the class's highest cell in the building, coloured through viridis from 0 to that
    highest cell; None when no cell reaches it."""
    import matplotlib

    room = completion.completed.rooms[room_index]
    maps = np.asarray(completion.heatmaps[:, completion.classes.index(class_name)], np.float64)
    top = float(maps.max()) if maps.size else 0.0
    values = maps[room_index] / top if top > 0 else np.zeros_like(maps[room_index])
    grid = values.shape[0]
    xs, ys = cell_centres(room.bounds, grid)
    rows, cols = np.nonzero(values >= HEATMAP_MIN)
    if not len(rows):
        return None
    cmap = matplotlib.colormaps["viridis"]
    z = room.bounds.min[2] + FLOOR_LIFT_M
    points = tuple((float(xs[c]), float(ys[r]), z) for r, c in zip(rows, cols, strict=True))
    colors = tuple(_rgba(cmap(float(values[r, c])), HEATMAP_ALPHA) for r, c in zip(rows, cols, strict=True))
    (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
    cell = ((x1 - x0) / grid, (y1 - y0) / grid, FLOOR_LIFT_M)
    return Marker(f"heatmap/{class_name}", room_index, "cube_list", scale=cell, points=points, colors=colors)


def _plan_markers(plan: Mapping[str, Any], rooms: Sequence[Room]) -> list[Marker]:
    markers = []
    points = [tuple(plan["start"])] + [tuple(w["position"]) for w in plan.get("waypoints", ())]
    if len(points) > 1:
        line = tuple((float(p[0]), float(p[1]), float(p[2])) for p in points)
        markers.append(Marker("plan", 0, "line_strip", scale=(PLAN_WIDTH_M, 0, 0), color=PLAN_COLOUR, points=line))
    by_id = {room.id: room for room in rooms}
    for i, room_id in enumerate(r for r in plan.get("unreachable", ()) if r in by_id):
        room = by_id[room_id]
        (x0, y0, z0), (x1, y1, _) = room.bounds.min, room.bounds.max
        centre = ((x0 + x1) / 2, (y0 + y1) / 2, z0 + FLOOR_LIFT_M)
        markers.append(Marker("unreachable", i, "cube", centre, (x1 - x0, y1 - y0, FLOOR_LIFT_M), UNREACHABLE_COLOUR))
    return markers


def heatmap_classes(completion: Completion, plan: Mapping[str, Any] | None) -> list[tuple[int, str]]:
    """Which (room index, class) heatmaps to draw: the plan's class in every room when a plan is given (and
    the class is one of the model's), else each placed blind node's class in its own room."""
    if plan is not None and plan.get("class") in completion.classes:
        return [(i, str(plan["class"])) for i in range(len(completion.completed.rooms))]
    pairs = {(i, b.label) for i, room in enumerate(completion.completed.rooms) for b in room.blind
             if b.position is not None and b.label in completion.classes}  # fmt: skip
    return sorted(pairs)


def scene_markers(
    completion: Completion, plan: Mapping[str, Any] | None = None, heatmaps: Iterable[tuple[int, str]] | None = None
) -> list[Marker]:
    """Every marker of a completion (rooms, observed objects, blind nodes, heatmaps: ``heatmaps`` pairs or
    ``heatmap_classes``) and of a ``beliefscene.plan/1`` plan dict (line strip, unreachable rooms)."""
    rooms = completion.completed.rooms
    markers = _room_markers(rooms) + _object_markers(rooms) + _blind_markers(rooms)
    for room_index, class_name in heatmap_classes(completion, plan) if heatmaps is None else heatmaps:
        cells = heatmap_markers(completion, room_index, class_name)
        if cells is not None:
            markers.append(cells)
    if plan is not None:
        markers.extend(_plan_markers(plan, rooms))
    return markers


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` rad about z."""
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def plot_markers(markers: Sequence[Marker], path: str | Path, title: str = "") -> Path:
    """Draw the markers from above (x right, y up, metres) to a PNG: boxes as rotated rectangles, cell lists
    as cells, line strips as lines, texts as labels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import Affine2D

    figure, axes = plt.subplots(figsize=(9, 7), dpi=110)
    order = {"unreachable": 0, "rooms": 1, "objects": 2, "blind": 4, "plan": 5}
    for marker in sorted(markers, key=lambda m: order.get(m.ns, 3 if m.ns.startswith("heatmap/") else 6)):
        if marker.kind in ("cube", "cube_list"):
            centres = marker.points if marker.kind == "cube_list" else (marker.position,)
            colours = marker.colors or (marker.color,) * len(centres)
            for (x, y, _z), colour in zip(centres, colours, strict=True):
                w, h = marker.scale[0], marker.scale[1]
                box = Rectangle((x - w / 2, y - h / 2), w, h, facecolor=colour, edgecolor="none" if
                                marker.kind == "cube_list" else (0, 0, 0, 0.6), linewidth=0.5)  # fmt: skip
                box.set_transform(Affine2D().rotate_around(x, y, marker.yaw) + axes.transData)
                axes.add_patch(box)
        elif marker.kind == "line_strip":
            xs, ys = [p[0] for p in marker.points], [p[1] for p in marker.points]
            axes.plot(xs, ys, color=marker.color, linewidth=1.5 if marker.ns == "plan" else 1.0,
                      marker="o" if marker.ns == "plan" else None, markersize=3)  # fmt: skip
        elif marker.kind == "text":
            axes.annotate(marker.text, marker.position[:2], fontsize=6 if marker.ns == "blind_labels" else 7,
                          ha="center", va="bottom" if marker.ns == "blind_labels" else "center",
                          color="black", weight="bold" if marker.ns == "room_labels" else "normal")  # fmt: skip
    axes.set_aspect("equal")
    axes.autoscale_view()
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_title(title, fontsize=9)
    path = Path(path)
    figure.savefig(path, bbox_inches="tight")
    plt.close(figure)
    return path
