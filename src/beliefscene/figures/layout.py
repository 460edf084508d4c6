"""Per-room composition figure (the paper's Fig. 3) and the completed floor plan (Fig. 4), as PNG.

Heatmap panels are drawn in metres with ``origin="lower"``: row = y up the page, col = x to the right.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Polygon, Rectangle
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

from beliefscene.composition.placement import EMPTY, MIN_THRESHOLD, argmax_layout, layout, resolve_threshold
from beliefscene.core.files import atomic_save_figure
from beliefscene.core.heatmaps import occupancy, room_footprints
from beliefscene.core.labels import CLASSES, map_label
from beliefscene.core.scene import Room, SceneGraph
from beliefscene.figures.text import OUTLINE, spaced

BLIND_COLOUR = "#00b000"
OBJECT_COLOUR = "#ff8000"
_PALETTE: list[tuple[float, float, float]] = [
    (float(r), float(g), float(b))
    for name, n in (("tab10", 10), ("Dark2", 8), ("Set2", 8), ("tab20b", 20))
    for r, g, b, _ in matplotlib.colormaps[name](np.arange(n))
]
"""Distinct colours first: layouts give them to the classes of one figure in order."""
OBJECT_LABEL_GAP_M = 0.4
"""An observed object's label is left out when another label was drawn within this many metres."""


def class_colours(order: Sequence[int]) -> dict[int, tuple[float, float, float]]:
    """Colour per class index for one figure: the classes in ``order`` get the palette in turn."""
    return {c: _PALETTE[k % len(_PALETTE)] for k, c in enumerate(order)}


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Save a figure as PNG atomically."""
    return atomic_save_figure(fig, path, dpi=dpi, bbox_inches="tight")


def observed_occupancy(room: Room, grid: int, classes: Sequence[str] = CLASSES) -> NDArray[np.float32]:
    """The model's input view of a room: binary occupancy ``[C, S, S]`` of its observed objects."""
    cls, masks = room_footprints(room, grid)
    occ = occupancy(cls, masks, len(CLASSES))
    if tuple(classes) == CLASSES:
        return occ
    out = np.zeros((len(classes), grid, grid), np.float32)
    for j, name in enumerate(classes):
        if name in CLASSES:
            out[j] = occ[CLASSES.index(name)]
    return out


def shown_classes(room: Room, maps: Sequence[NDArray[np.floating]], classes: Sequence[str], limit: int) -> list[int]:
    """Class indices to draw: the room's blind classes, then its observed ones, then the strongest others."""
    index = {name: i for i, name in enumerate(classes)}
    order: list[int] = []
    for label in [b.label for b in room.blind] + [o.label for o in room.objects]:
        c = map_label(label)
        if c in index and index[c] not in order:
            order.append(index[c])
    peaks = np.max(np.stack([np.max(m, axis=(1, 2)) for m in maps]), axis=0)
    for c in np.argsort(-peaks, kind="stable"):
        if peaks[c] > 0 and int(c) not in order:
            order.append(int(c))
    return order[:limit]


def _layout_image(values: NDArray[np.int64], colours: dict[int, tuple[float, float, float]]) -> NDArray[np.float64]:
    """``[S, S]`` layout -> RGB ``[S, S, 3]`` (white = empty)."""
    rgb = np.ones((*values.shape, 3))
    for c in np.unique(values):
        if c != EMPTY:
            rgb[values == c] = colours[int(c)]
    return rgb


def _draw_objects(ax: Axes, room: Room, with_labels: bool) -> None:
    for obj in room.objects:
        w, h = (obj.size[0], obj.size[1]) if obj.size is not None else (0.1, 0.1)
        rect = Rectangle(
            (obj.position[0] - w / 2, obj.position[1] - h / 2),
            w,
            h,
            angle=float(np.degrees(obj.yaw)),
            rotation_point="center",
            fill=False,
            edgecolor=OBJECT_COLOUR,
            linewidth=1.2,
        )
        ax.add_patch(rect)
    if with_labels:
        points = [(o.position[0], o.position[1]) for o in room.objects]
        for i in spaced(points, OBJECT_LABEL_GAP_M):
            ax.text(*points[i], room.objects[i].label, fontsize=6, ha="center", va="center", path_effects=OUTLINE)


def _draw_blind(ax: Axes, room: Room) -> None:
    for node in room.blind:
        if node.position is None:
            continue
        ax.plot(node.position[0], node.position[1], "*", color=BLIND_COLOUR, markersize=13, markeredgecolor="k")
        ax.annotate(
            node.label, node.position[:2], xytext=(4, 4), textcoords="offset points", fontsize=7, color="#006000"
        )


def _layout_steps(maps: NDArray[np.floating], threshold: float | None) -> list[tuple[str, NDArray[np.int64]]]:
    """The layout construction of one heatmap stack ``[C, S, S]``: the argmax of the cells whose largest value
    is at least ``MIN_THRESHOLD`` (below it the argmax of near-zero values is noise), then thresholded."""
    raw = argmax_layout(maps)
    raw[np.max(maps, axis=0) < MIN_THRESHOLD] = EMPTY
    level = resolve_threshold(maps, threshold)
    return [(f"argmax (max >= {MIN_THRESHOLD:g})", raw), (f"layout (threshold {level:.2f})", layout(maps, threshold))]


def plot_room_composition(
    room: Room,
    predicted: NDArray[np.floating],
    path: str | Path,
    observed: NDArray[np.floating] | None = None,
    truth: NDArray[np.floating] | None = None,
    threshold: float | None = None,
    classes: Sequence[str] = CLASSES,
    max_classes: int = 5,
    title: str | None = None,
) -> Path:
    """One room as in the paper's Fig. 3: rows input / predicted / ground truth (when given); columns
    the heatmaps ``[C, S, S]`` of the classes present (each panel scaled to its own max, its colour bar
    from 0 to it), then the argmax layout, the thresholded layout, and (predicted row) the placed blind nodes
    (stars) over the layout and the observed objects (boxes)."""
    grid = predicted.shape[-1]
    observed = observed_occupancy(room, grid, classes) if observed is None else observed
    rows: list[tuple[str, NDArray[np.floating]]] = [("input (observed)", observed), ("predicted", predicted)]
    if truth is not None:
        rows.append(("ground truth", truth))
    shown = shown_classes(room, [m for _, m in rows], classes, max_classes)
    ncols = len(shown) + 3
    fig = Figure(figsize=(2.3 * ncols, 2.4 * len(rows) + 0.8))
    axes = fig.subplots(len(rows), ncols, squeeze=False)
    (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
    extent = (x0, x1, y0, y1)
    steps = [_layout_steps(maps, threshold) for _, maps in rows]
    used = {int(v) for row in steps for _, values in row for v in np.unique(values) if v != EMPTY}
    colours = class_colours([c for c in shown if c in used] + sorted(used - set(shown)))
    for r, (name, maps) in enumerate(rows):
        for k, c in enumerate(shown):
            ax = axes[r, k]
            peak = max(1e-6, float(maps[c].max()))
            image = ax.imshow(maps[c], origin="lower", extent=extent, cmap="magma", vmin=0, vmax=peak,
                              interpolation="nearest")  # fmt: skip
            bar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03, ticks=[0, peak])
            bar.ax.set_yticklabels(["0", f"{peak:.2f}"], fontsize=6)
            ax.set_title(classes[c].replace("_", " "), fontsize=8)
        for k, (label, values) in enumerate(steps[r]):
            ax = axes[r, len(shown) + k]
            ax.imshow(_layout_image(values, colours), origin="lower", extent=extent, interpolation="nearest")
            ax.set_title(label, fontsize=8)
        ax = axes[r, -1]
        if name == "predicted":
            ax.imshow(
                _layout_image(steps[r][1][1], colours),
                origin="lower",
                extent=extent,
                interpolation="nearest",
                alpha=0.45,
            )
            _draw_objects(ax, room, with_labels=False)
            _draw_blind(ax, room)
            ax.set_title("placed blind nodes", fontsize=8)
        elif name.startswith("input"):
            ax.imshow(np.ones((grid, grid, 3)), origin="lower", extent=extent)
            _draw_objects(ax, room, with_labels=True)
            ax.set_title("observed objects", fontsize=8)
        else:
            ax.axis("off")
        axes[r, 0].set_ylabel(name, fontsize=9)
    for (r, k), ax in np.ndenumerate(axes):
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        # metres on the left column and the bottom row only (each tick label costs drawing time)
        ax.tick_params(labelsize=6, labelleft=k == 0, labelbottom=r == len(rows) - 1)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.yaxis.set_major_locator(MaxNLocator(4))
    handles = [Patch(color=colour, label=classes[c]) for c, colour in colours.items()]
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=min(8, len(handles)), fontsize=7, frameon=False)
    fig.suptitle(title or f"room {room.id}" + (f" ({room.type})" if room.type else ""), fontsize=10)
    # fixed margins: tight_layout and a tight bounding box would draw the figure twice more (2.5 s a room)
    fig.subplots_adjust(left=0.045, right=0.985, bottom=0.16, top=0.86, wspace=0.45, hspace=0.35)
    return atomic_save_figure(fig, path, dpi=110)


def plot_completed_floorplan(scene: SceneGraph, path: str | Path, title: str | None = None) -> Path:
    """The completed building top-down (Fig. 4): ``figures.floorplan.plot_floorplan`` when available,
    else a plain plan of room boxes, observed objects and placed blind nodes (stars)."""
    path = Path(path)
    title = title or f"completed BSG {scene.id}"
    try:
        from beliefscene.figures.floorplan import plot_floorplan
    except ImportError:
        pass
    else:
        plot_floorplan(scene, path, title=title)
        return path
    fig = Figure(figsize=(8, 7))
    ax = fig.subplots()
    for room in scene.rooms:
        (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
        if room.polygon:
            ax.add_patch(Polygon(room.polygon, closed=True, fill=False, edgecolor="#c00000", linewidth=1.5))
        else:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="#c00000", linewidth=1.5))
        name = room.id + (f" ({room.type})" if room.type else "")
        ax.text((x0 + x1) / 2, y1 - 0.15, name, ha="center", va="top", fontsize=8, color="#c00000")
        _draw_objects(ax, room, with_labels=True)
        _draw_blind(ax, room)
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    return save_figure(fig, path)
