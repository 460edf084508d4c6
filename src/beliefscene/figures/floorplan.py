"""Top-down floor plan of a scene graph: rooms, oriented object boxes coloured by class, blind nodes."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon, Rectangle

from beliefscene.core.files import atomic_save_figure
from beliefscene.core.labels import CLASS_INDEX, CLASSES, lookup_label, map_label
from beliefscene.core.scene import ObjectNode, SceneGraph
from beliefscene.figures.text import OUTLINE, spaced

BLIND_COLOUR = "#d62728"
THIN = frozenset({"window", "door", "picture", "curtain", "mirror", "towel", "clock"})
"""Wall-mounted classes, drawn on top of the floor furniture."""
STAR_LABEL_GAP_M = 0.6
"""A blind node's label is left out when a label of its room was drawn within this many metres."""


FIXED_COLOURS = {"door": (0.55, 0.3, 0.1, 1.0), "window": (0.2, 0.75, 0.95, 1.0), "curtain": (0.95, 0.6, 0.8, 1.0)}


def class_colour(label: str) -> tuple[float, float, float, float]:
    """A fixed colour per class (tab20 + tab20b, openings fixed); raw labels map through the
    synonym table first (``couch`` -> sofa); grey for unknown labels."""
    label = map_label(label) or label
    if label in FIXED_COLOURS:
        return FIXED_COLOURS[label]
    index = CLASS_INDEX.get(label)
    if index is None:
        return (0.6, 0.6, 0.6, 1.0)
    cmap = plt.get_cmap("tab20") if index < 20 else plt.get_cmap("tab20b")
    return tuple(cmap(index % 20))  # type: ignore[return-value]


def object_corners(obj: ObjectNode) -> list[tuple[float, float]]:
    """The four XY corners (m) of an object's oriented footprint (a small square when size is None)."""
    w, d = (obj.size[0], obj.size[1]) if obj.size is not None else (0.1, 0.1)
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    x, y = obj.position[0], obj.position[1]
    return [
        (x + u * c - v * s, y + u * s + v * c)
        for u, v in ((-w / 2, -d / 2), (w / 2, -d / 2), (w / 2, d / 2), (-w / 2, d / 2))
    ]


def _draw_level(ax: plt.Axes, scene: SceneGraph, level: int, labels: bool, edges: bool) -> set[str]:
    used: set[str] = set()
    rooms = [r for r in scene.rooms if r.level == level]
    centres = {}
    for room in rooms:
        (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.6, ec="black", zorder=2.5))
        centres[room.id] = ((x0 + x1) / 2, (y0 + y1) / 2)
        ax.text(
            x0 + 0.1,
            y1 - 0.1,
            f"{room.type or 'room'} ({room.id})",
            fontsize=6,
            va="top",
            ha="left",
            weight="bold",
            zorder=8,  # above the blind nodes and their labels
            bbox={"fc": "white", "ec": "none", "alpha": 0.9, "pad": 0.5},
        )
        # structure (walls, floors, ceilings: labels the synonym table ignores) is not drawn
        shown = [o for o in room.objects if lookup_label(o.label) != "-"]
        ordered = sorted(shown, key=lambda o: (map_label(o.label) in THIN, o.position[2]))
        for obj in ordered:
            label = map_label(obj.label) or "unknown"
            colour = class_colour(label)
            used.add(label)
            thin = label in THIN
            ax.add_patch(
                Polygon(
                    object_corners(obj),
                    closed=True,
                    fc=colour,
                    ec="black" if not thin else colour,
                    lw=0.3 if not thin else 1.2,
                    alpha=0.9,
                    zorder=3 if thin else 2,
                )
            )
            big = obj.size is not None and obj.size[0] * obj.size[1] > 0.25 and not thin
            if labels and big:
                ax.text(
                    obj.position[0],
                    obj.position[1],
                    label.replace("_", " "),
                    fontsize=3.5,
                    ha="center",
                    va="center",
                    zorder=4,
                )
        placed = [b for b in room.blind if b.position is not None]
        points = [(b.position[0], b.position[1]) for b in placed if b.position is not None]
        for blind in placed:
            assert blind.position is not None
            ax.plot(
                blind.position[0],
                blind.position[1],
                marker="*",
                ms=11,
                mfc=BLIND_COLOUR,
                mec="black",
                mew=0.5,
                zorder=7,
                ls="none",
            )
        for i in spaced(points, STAR_LABEL_GAP_M):
            ax.text(
                points[i][0] + 0.12,
                points[i][1] + 0.12,
                placed[i].label,
                fontsize=5,
                color=BLIND_COLOUR,
                weight="bold",
                zorder=7,
                path_effects=OUTLINE,
            )
    if edges:
        for a, b in scene.edges:
            if a in centres and b in centres:
                (xa, ya), (xb, yb) = centres[a], centres[b]
                ax.plot([xa, xb], [ya, yb], color="#1f77b4", lw=0.6, ls="--", alpha=0.6, zorder=5)
    return used


def plot_floorplan(
    scene: SceneGraph, path: str | Path, title: str | None = None, edges: bool = True, labels: bool = True
) -> None:
    """Write a top-down PNG of the scene (one panel per level) to ``path``, atomically."""
    levels = sorted({room.level for room in scene.rooms}) or [0]
    spans = []
    for level in levels:
        rooms = [r for r in scene.rooms if r.level == level]
        spans.append(
            (
                max(r.bounds.max[0] for r in rooms) - min(r.bounds.min[0] for r in rooms),
                max(r.bounds.max[1] for r in rooms) - min(r.bounds.min[1] for r in rooms),
            )
        )
    width = min(16.0, max(6.0, 0.55 * max(s[0] for s in spans)))
    height = sum(min(9.0, max(2.5, 0.55 * s[1] * width / (0.55 * max(1e-3, s[0])))) for s in spans) + 1.5
    fig, axes = plt.subplots(len(levels), 1, figsize=(width, min(height, 20.0)), squeeze=False)
    used: set[str] = set()
    for ax, level in zip(axes[:, 0], levels, strict=True):
        used |= _draw_level(ax, scene, level, labels, edges)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x (m)", fontsize=7)
        ax.set_ylabel("y (m)", fontsize=7)
        ax.tick_params(labelsize=6)
        if len(levels) > 1:
            ax.set_title(f"level {level}", fontsize=8)
    handles: list[Patch | Line2D] = [
        Patch(fc=class_colour(c), ec="black", lw=0.3, label=c) for c in CLASSES if c in used
    ]
    handles += [Patch(fc=class_colour(u), label=u) for u in sorted(used - set(CLASSES))]
    if any(b.position is not None for r in scene.rooms for b in r.blind):
        handles.append(Line2D([], [], marker="*", ls="none", mfc=BLIND_COLOUR, mec="black", ms=10, label="blind node"))
    fig.legend(handles=handles, loc="lower center", ncol=min(9, len(handles)), fontsize=6, frameon=False)
    fig.suptitle(title or scene.id, fontsize=9)
    fig.tight_layout(rect=(0, 0.03 + 0.012 * math.ceil(len(handles) / 9), 1, 0.97))
    try:
        atomic_save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)
