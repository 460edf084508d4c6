"""Top-down floor plan of a scene graph: rooms, oriented object boxes coloured by class, blind nodes.

One panel per level, side by side or stacked (whichever draws the building larger), at one scale in
inches per metre, so that label sizes are known in metres before drawing: labels are placed where their
estimated boxes (``figures.text``) overlap no other label and no star, or left out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from beliefscene.core.classes import WALL_MOUNTED
from beliefscene.core.files import atomic_save_figure
from beliefscene.core.labels import CLASS_INDEX, CLASSES, lookup_label, map_label
from beliefscene.core.scene import BlindNode, ObjectNode, Room, SceneGraph
from beliefscene.figures.text import OUTLINE, Box, beside, first_free, inside, square, text_size

BLIND_COLOUR = "#d62728"
FIXED_COLOURS = {"door": (0.55, 0.3, 0.1, 1.0), "window": (0.2, 0.75, 0.95, 1.0), "curtain": (0.95, 0.6, 0.8, 1.0)}
DPI = 110
PNG = {"compress_level": 3}
"""PIL's options for the figures' PNGs: zlib level 3 writes them 40% faster than the default 6, a fifth larger."""

# Layout in inches (a level's panel: its plan at SCALE_IN_PER_M, with the metres left of and under it).
MAX_SCALE_IN_PER_M = 0.7
MAX_WIDTH_IN, MAX_HEIGHT_IN, MIN_WIDTH_IN = 16.0, 20.0, 6.0
MARGIN_M = 0.4
"""Free floor around the rooms of a level."""
_PANEL_LEFT_IN, _PANEL_BOTTOM_IN, _PANEL_TOP_IN = 0.55, 0.42, 0.25
_TOP_IN, _RIGHT_IN, _LEGEND_PT = 0.3, 0.15, 6
_ROOM_PT, _BLIND_PT, _OBJECT_PT, _STAR_PT = 6, 5, 4.5, 11


def class_colour(label: str) -> tuple[float, float, float, float]:
    """A fixed colour per class (tab20 + tab20b, openings fixed); raw labels map through the
    synonym table first (``couch`` -> sofa); grey for unknown labels."""
    label = map_label(label) or label
    if label in FIXED_COLOURS:
        return FIXED_COLOURS[label]
    index = CLASS_INDEX.get(label)
    if index is None:
        return (0.6, 0.6, 0.6, 1.0)
    cmap = matplotlib.colormaps["tab20" if index < 20 else "tab20b"]
    return tuple(cmap(index % 20))  # type: ignore[return-value]


def object_corners(obj: ObjectNode | BlindNode) -> list[tuple[float, float]]:
    """The four XY corners (m) of an object's (or a placed blind node's) oriented footprint (a small square
    when size is None)."""
    w, d = (obj.size[0], obj.size[1]) if obj.size is not None else (0.1, 0.1)
    assert obj.position is not None
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    x, y = obj.position[0], obj.position[1]
    return [
        (x + u * c - v * s, y + u * s + v * c)
        for u, v in ((-w / 2, -d / 2), (w / 2, -d / 2), (w / 2, d / 2), (-w / 2, d / 2))
    ]


@dataclass(frozen=True)
class LevelPanel:
    """A level's rooms and the metres its panel shows: ``(x0, y0, x1, y1)``."""

    level: int
    rooms: tuple[Room, ...]
    extent: Box

    @property
    def size(self) -> tuple[float, float]:
        return self.extent[2] - self.extent[0], self.extent[3] - self.extent[1]


def level_panels(scene: SceneGraph) -> list[LevelPanel]:
    """One panel per level of the scene, lowest first, with MARGIN_M of floor around its rooms."""
    out = []
    for level in sorted({room.level for room in scene.rooms}):
        rooms = tuple(r for r in scene.rooms if r.level == level)
        x0, y0 = min(r.bounds.min[0] for r in rooms) - MARGIN_M, min(r.bounds.min[1] for r in rooms) - MARGIN_M
        x1, y1 = max(r.bounds.max[0] for r in rooms) + MARGIN_M, max(r.bounds.max[1] for r in rooms) + MARGIN_M
        out.append(LevelPanel(level, rooms, (x0, y0, x1, y1)))
    return out


def arrangement(sizes: Sequence[tuple[float, float]], titled: bool) -> tuple[bool, float]:
    """Whether the level panels go side by side (else stacked), and the scale in inches per metre: the larger
    that keeps the figure within MAX_WIDTH_IN x MAX_HEIGHT_IN (less the legend's room)."""
    top = _PANEL_TOP_IN if titled else 0.0
    fixed_w, fixed_h = _PANEL_LEFT_IN + _RIGHT_IN, _TOP_IN + _PANEL_BOTTOM_IN + top + 0.6
    row_w, row_h = sum(w for w, _ in sizes), max(h for _, h in sizes)
    col_w, col_h = max(w for w, _ in sizes), sum(h for _, h in sizes)
    n = len(sizes)
    side = min((MAX_WIDTH_IN - n * fixed_w) / row_w, (MAX_HEIGHT_IN - fixed_h) / row_h)
    stacked = min((MAX_WIDTH_IN - fixed_w) / col_w, (MAX_HEIGHT_IN - n * fixed_h) / col_h)
    return side >= stacked, max(0.05, min(MAX_SCALE_IN_PER_M, max(side, stacked)))


@dataclass(frozen=True)
class PanelGrid:
    """Where the level panels go, in inches: each panel's plot (``boxes``: width and height at ``scale`` inches
    per metre) with the metres' ticks left of and under it, side by side or stacked, ``gap`` more to the right
    of each."""

    boxes: tuple[tuple[float, float], ...]
    side: bool
    scale: float
    titled: bool
    gap: float = 0.0

    @property
    def top(self) -> float:
        """Room above each plot for its level's title."""
        return _PANEL_TOP_IN if self.titled else 0.0

    @property
    def cells(self) -> list[tuple[float, float]]:
        """Width and height of each panel with its ticks, title and gap."""
        return [(w + _PANEL_LEFT_IN + self.gap, h + _PANEL_BOTTOM_IN + self.top) for w, h in self.boxes]

    @property
    def size(self) -> tuple[float, float]:
        """Width and height of all the panels together."""
        widths, heights = zip(*self.cells, strict=True)
        return (sum(widths), max(heights)) if self.side else (max(widths), sum(heights))

    def rects(self, left: float, top: float, figure: tuple[float, float]) -> list[tuple[float, float, float, float]]:
        """Each plot's axes rectangle, in fractions of a ``figure`` (width, height) inches, the grid's top left
        corner at (``left``, ``top``) inches from the figure's bottom left."""
        width, height = figure
        out = []
        x, y = left, top
        for (w, h), (cw, ch) in zip(self.boxes, self.cells, strict=True):
            out.append(((x + _PANEL_LEFT_IN) / width, (y - self.top - h) / height, w / width, h / height))
            if self.side:
                x += cw
            else:
                y -= ch
        return out


def panel_grid(panels: Sequence[LevelPanel], gap: float = 0.0) -> PanelGrid:
    """The grid of ``panels`` at the largest scale that fits (``arrangement``); titled when there are several."""
    titled = len(panels) > 1
    side, scale = arrangement([panel.size for panel in panels], titled)
    return PanelGrid(
        tuple((w * scale, h * scale) for w, h in (panel.size for panel in panels)), side, scale, titled, gap
    )


def style_panel(ax: Axes, panel: LevelPanel, titled: bool) -> None:
    """A panel's limits (its extent), metre ticks and, when ``titled``, its level as the title."""
    ax.set_xlim(panel.extent[0], panel.extent[2])
    ax.set_ylim(panel.extent[1], panel.extent[3])
    ax.set_xlabel("x (m)", fontsize=7, labelpad=2)
    ax.set_ylabel("y (m)", fontsize=7, labelpad=2)
    ax.tick_params(labelsize=6)
    if titled:
        ax.set_title(f"level {panel.level}", fontsize=8, pad=4, y=1.0)


class PanelLabels:
    """The label boxes (metres) taken on one panel, and the stars' boxes labels keep clear of where they can."""

    def __init__(self, ax: Axes, scale: float, bounds: Box, stars: Sequence[Box]) -> None:
        self.ax, self.scale, self.bounds = ax, scale, bounds
        self.taken: list[Box] = []
        self.stars = list(stars)

    def size(self, text: str, fontsize: float, bold: bool = False) -> tuple[float, float]:
        w, h = text_size(text, fontsize, bold)
        return w / self.scale, h / self.scale

    def place(self, candidates: Sequence[Box], within: Box | None = None, own: Box | None = None) -> Box | None:
        """The first candidate inside the panel (and ``within``) that overlaps no label and no star; else (a
        star's label, ``own`` its star's box) the first that overlaps no label and not its own star. It is taken."""
        candidates = [b for b in candidates if within is None or inside(b, within)]
        box = first_free(candidates, self.taken + self.stars, self.bounds)
        if box is None and own is not None:
            box = first_free(candidates, [*self.taken, own], self.bounds)
        if box is not None:
            self.taken.append(box)
        return box

    def in_corner(self, names: Sequence[str], fontsize: float, room: Box, pad: float) -> tuple[Box, str] | None:
        """The first of ``names`` (in bold, ``pad`` metres around it) that fits a corner of ``room`` (top left,
        top right, bottom left, bottom right) overlapping no label and no star: its padded box (taken) and
        the name; None when none fits."""
        x0, y0, x1, y1 = room
        for name in names:
            w, h = self.size(name, fontsize, bold=True)
            w, h = w + 2 * pad, h + 2 * pad
            corners = [
                (x0 + pad, y1 - pad - h),
                (x1 - pad - w, y1 - pad - h),
                (x0 + pad, y0 + pad),
                (x1 - pad - w, y0 + pad),
            ]
            box = self.place([(u, v, u + w, v + h) for u, v in corners], within=room)
            if box is not None:
                return box, name
        return None


def _draw_level(ax: Axes, scene: SceneGraph, level: LevelPanel, scale: float, labels: bool, edges: bool) -> set[str]:
    used: set[str] = set()
    star = _STAR_PT / 72 / scale / 2
    placed = [b for room in level.rooms for b in room.blind if b.position is not None]
    stars = [(b.position[0], b.position[1]) for b in placed if b.position is not None]
    star_boxes = [square(x, y, star) for x, y in stars]
    text = PanelLabels(ax, scale, level.extent, star_boxes)
    outlines, centres = [], {}
    floor: list[tuple[list[tuple[float, float]], tuple[float, float, float, float]]] = []
    thin: list[tuple[list[tuple[float, float]], tuple[float, float, float, float]]] = []
    names: list[tuple[float, float, str]] = []
    for room in level.rooms:
        (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
        outlines.append([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)])
        centres[room.id] = ((x0 + x1) / 2, (y0 + y1) / 2)
        pad = 0.06 / scale
        found = text.in_corner((f"{room.type or 'room'} ({room.id})", room.id), _ROOM_PT, (x0, y0, x1, y1), pad)
        if found is not None:
            corner, name = found
            names.append((corner[0] + pad, corner[3] - pad, name))
        # structure (walls, floors, ceilings: labels the synonym table ignores) is not drawn
        shown = [o for o in room.objects if lookup_label(o.label) != "-"]
        for obj in sorted(shown, key=lambda o: (o.class_name in WALL_MOUNTED, o.position[2])):
            label = obj.class_name or "unknown"
            used.add(label)
            (thin if label in WALL_MOUNTED else floor).append((object_corners(obj), class_colour(label)))
    ax.add_collection(LineCollection(outlines, colors="black", linewidths=1.6, zorder=2.5))
    for shapes, zorder, edge, width in ((floor, 2, None, 0.3), (thin, 3, "self", 1.2)):
        if shapes:
            faces = [colour for _, colour in shapes]
            ax.add_collection(PatchCollection([Polygon(corners, closed=True) for corners, _ in shapes],
                                              facecolors=faces, edgecolors=faces if edge else "black",
                                              linewidths=width, alpha=0.9, zorder=zorder))  # fmt: skip
    for x, y, name in names:
        ax.text(x, y, name, fontsize=_ROOM_PT, va="top", ha="left", weight="bold", zorder=8,
                bbox={"fc": "white", "ec": "none", "alpha": 0.9, "pad": 0.5})  # fmt: skip
    if labels:
        _object_labels(text, level)
    if placed:  # the placed boxes, dashed: wall objects lie on the wall line
        boxes = [Polygon(object_corners(b), closed=True) for b in placed]
        ax.add_collection(PatchCollection(boxes, facecolors="none", edgecolors=BLIND_COLOUR, linewidths=1.4,
                                          linestyles="--", zorder=6))  # fmt: skip
    if stars:
        ax.plot([x for x, _ in stars], [y for _, y in stars], marker="*", ms=_STAR_PT, mfc=BLIND_COLOUR, mec="black",
                mew=0.5, zorder=7, ls="none")  # fmt: skip
    for blind, (x, y), own in zip(placed, stars, star_boxes, strict=True):
        w, h = text.size(blind.label, _BLIND_PT, bold=True)
        box = text.place(beside(x, y, w, h, star, 0.02 / scale), own=own)
        if box is not None:
            ax.text(box[0], box[1], blind.label, fontsize=_BLIND_PT, color=BLIND_COLOUR, weight="bold", ha="left",
                    va="bottom", zorder=7, path_effects=OUTLINE)  # fmt: skip
    if edges:
        links = [[centres[a], centres[b]] for a, b in scene.edges if a in centres and b in centres]
        ax.add_collection(LineCollection(links, colors="#1f77b4", linewidths=0.6, linestyles="--", alpha=0.6,
                                         zorder=5))  # fmt: skip
    return used


def _object_labels(text: PanelLabels, level: LevelPanel) -> None:
    """Class names on the floor furniture whose footprint holds them (and no other label)."""
    for room in level.rooms:
        for obj in room.objects:
            label = obj.class_name
            if label is None or label in WALL_MOUNTED or obj.size is None or lookup_label(obj.label) == "-":
                continue
            name = label.replace("_", " ")
            w, h = text.size(name, _OBJECT_PT)
            xs, ys = zip(*object_corners(obj), strict=True)
            x, y = obj.position[0], obj.position[1]
            box = text.place(
                [(x - w / 2, y - h / 2, x + w / 2, y + h / 2)], within=(min(xs), min(ys), max(xs), max(ys))
            )
            if box is not None:
                text.ax.text(x, y, name, fontsize=_OBJECT_PT, ha="center", va="center", zorder=4, path_effects=OUTLINE)


def plot_floorplan(
    scene: SceneGraph, path: str | Path, title: str | None = None, edges: bool = True, labels: bool = True
) -> None:
    """Write a top-down PNG of the scene (one panel per level) to ``path``, atomically."""
    atomic_save_figure(floorplan_figure(scene, title, edges, labels), path, dpi=DPI, pil_kwargs=PNG)


def floorplan_figure(scene: SceneGraph, title: str | None = None, edges: bool = True, labels: bool = True) -> Figure:
    """The top-down figure of the scene: one panel per level, the legend of the classes drawn under them;
    ``edges``: the room connections as dashed lines, ``labels``: class names on the larger objects."""
    levels = level_panels(scene) or [LevelPanel(0, (), (0.0, 0.0, 1.0, 1.0))]
    grid = panel_grid(levels)
    plan_w, plan_h = grid.size
    width = max(MIN_WIDTH_IN, plan_w + _RIGHT_IN)

    fig = Figure(dpi=DPI)
    FigureCanvasAgg(fig)
    used: set[str] = set()
    axes = []
    for lv in levels:
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        axes.append(ax)
        if lv.rooms:
            used |= _draw_level(ax, scene, lv, grid.scale, labels, edges)
        style_panel(ax, lv, grid.titled)
    handles: list[Patch | Line2D] = [
        Patch(fc=class_colour(c), ec="black", lw=0.3, label=c) for c in CLASSES if c in used
    ]
    handles += [Patch(fc=class_colour(u), label=u) for u in sorted(used - set(CLASSES))]
    if any(b.position is not None for r in scene.rooms for b in r.blind):
        handles.append(Line2D([], [], marker="*", ls="none", mfc=BLIND_COLOUR, mec="black", ms=10, label="blind node"))
    entry = max((text_size(str(h.get_label()), _LEGEND_PT)[0] for h in handles), default=0.0) + 4.8 * _LEGEND_PT / 72
    ncol = max(1, min(len(handles), int((width - 0.2) / entry)))
    legend_h = math.ceil(len(handles) / ncol) * 1.7 * _LEGEND_PT / 72 + 0.15 if handles else 0.0
    height = _TOP_IN + plan_h + legend_h
    fig.set_size_inches(width, height)
    for ax, rect in zip(
        axes, grid.rects((width - plan_w - _RIGHT_IN) / 2, height - _TOP_IN, (width, height)), strict=True
    ):
        ax.set_position(rect)
    if handles:
        fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.04 / height), ncol=ncol,
                   fontsize=_LEGEND_PT, frameon=False)  # fmt: skip
    fig.text(0.5, 1 - 0.08 / height, title or scene.id, ha="center", va="top", fontsize=9)
    return fig
