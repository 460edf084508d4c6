"""Per-room composition figure (the paper's Fig. 3) and the completed floor plan (Fig. 4), as PNG.

Heatmap panels are drawn in metres with ``origin="lower"``: row = y up the page, col = x to the right.
The composition figure is laid out in inches from estimated text sizes (``figures.text``), never by
measuring drawn text, and the figure of one panel arrangement is kept and redrawn for the next room:
building its 20-odd axes and colour bars again took more than half of a room's time (issue 21).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator, NullLocator
from numpy.typing import NDArray

from beliefscene.composition.proposals import PROPOSAL_PROBABILITY
from beliefscene.composition.room_layout import EMPTY, MIN_THRESHOLD, argmax_layout, layout, resolve_threshold
from beliefscene.core.files import atomic_save_figure
from beliefscene.core.heatmaps import occupancy, room_footprints
from beliefscene.core.labels import CLASSES, map_label
from beliefscene.core.scene import Room, SceneGraph
from beliefscene.figures.floorplan import PNG, object_corners, plot_floorplan
from beliefscene.figures.text import OUTLINE, Box, beside, first_free, move_inside, text_size

SHOWN_PRESENCE = PROPOSAL_PROBABILITY
"""A class not seen in a room takes part in its predicted layout from this presence on (the proposals' own
threshold: a class the room would be proposed)."""

BLIND_COLOUR = "#00b000"
OBJECT_COLOUR = "#ff8000"
_PALETTE: list[tuple[float, float, float]] = [
    (float(r), float(g), float(b))
    for name, n in (("tab10", 10), ("Dark2", 8), ("Set2", 8), ("tab20b", 20))
    for r, g, b, _ in matplotlib.colormaps[name](np.arange(n))
]
"""Distinct colours first: layouts give them to the classes of one figure in order."""
DPI = 110

# The composition figure's layout, in inches.
PANEL_IN = 1.8
"""The longer side of a panel; the other follows the room's aspect (metres to scale) down to MIN_PANEL_IN."""
MIN_PANEL_IN = 0.55
_BAR_IN = 0.06 + 0.09 + 0.3
"""The colour bar beside a heatmap panel: gap, bar, tick labels."""
_COL_GAP_IN = 0.3
_LEFT_IN = 0.7
"""Row names and the metres of the left column."""
_RIGHT_IN = 0.12
_TOP_IN = 0.62
"""The figure's title, then the panels' titles."""
_ROW_GAP_IN = 0.3
"""The titles of the next row's panels."""
_TICKS_IN = 0.3
"""The metres under the bottom row."""
_TITLE_PT, _TICK_PT, _LEGEND_PT, _OBJECT_PT, _BLIND_PT, _ROW_PT = 8, 6, 7, 6, 7, 9
_ROW_NAMES = ("input\n(observed)", "predicted", "ground\ntruth")
"""Two lines at most, so that a name fits beside the lowest panels (its length: MIN_PANEL_IN + _ROW_GAP_IN)."""
_STAR_PT = 13
_TITLE_PAD_PT = 6
"""Above the colour bars' top labels (they reach 3 points over the panel)."""
_MAX_FIGURES = 8
"""Composition figures (one per panel arrangement) kept per thread."""


def class_colours(order: Sequence[int]) -> dict[int, tuple[float, float, float]]:
    """Colour per class index for one figure: the classes in ``order`` get the palette in turn."""
    return {c: _PALETTE[k % len(_PALETTE)] for k, c in enumerate(order)}


def save_figure(fig: Figure, path: str | Path, dpi: int = DPI) -> Path:
    """Save a figure as PNG atomically."""
    return atomic_save_figure(fig, path, dpi=dpi, pil_kwargs=PNG)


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


def room_classes(room: Room, classes: Sequence[str], presence: NDArray[np.floating] | None = None) -> NDArray[np.bool_]:
    """``[C]`` the classes a room holds for its predicted layout: observed, blind, or (``presence`` ``[C]``)
    at least ``SHOWN_PRESENCE`` likely to be there unseen; every class when the room names none."""
    names = {o.class_name for o in room.objects} | {b.class_name for b in room.blind}
    held = np.array([name in names for name in classes], bool)
    if presence is not None:
        held |= np.asarray(presence, np.float64) >= SHOWN_PRESENCE
    return held if held.any() else np.ones(len(classes), bool)


def _layout_image(values: NDArray[np.int64], colours: dict[int, tuple[float, float, float]]) -> NDArray[np.float64]:
    """``[S, S]`` layout -> RGB ``[S, S, 3]`` (white = empty)."""
    rgb = np.ones((*values.shape, 3))
    for c in np.unique(values):
        if c != EMPTY:
            rgb[values == c] = colours[int(c)]
    return rgb


def _layout_steps(maps: NDArray[np.floating], threshold: float | None) -> list[tuple[str, NDArray[np.int64]]]:
    """The layout construction of one heatmap stack ``[C, S, S]``: the argmax of the cells whose largest value
    is at least ``MIN_THRESHOLD`` (below it the argmax of near-zero values is noise), then thresholded."""
    raw = argmax_layout(maps)
    raw[np.max(maps, axis=0) < MIN_THRESHOLD] = EMPTY
    level = resolve_threshold(maps, threshold)
    return [(f"argmax (max >= {MIN_THRESHOLD:g})", raw), (f"layout (threshold {level:.2f})", layout(maps, threshold))]


def panel_size(width_m: float, depth_m: float) -> tuple[float, float]:
    """Width and height (inches) of a panel showing ``width_m`` x ``depth_m`` metres: to scale, the longer side
    ``PANEL_IN``; a side that would be under ``MIN_PANEL_IN`` (a long corridor) is stretched to it."""
    ratio = max(depth_m, 1e-6) / max(width_m, 1e-6)
    w, h = (PANEL_IN, PANEL_IN * ratio) if ratio <= 1 else (PANEL_IN / ratio, PANEL_IN)
    return max(w, MIN_PANEL_IN), max(h, MIN_PANEL_IN)


def _legend_columns(labels: Sequence[str], width_in: float) -> int:
    """Legend columns (at most 8) that fit ``width_in``: an entry is its patch, its text and the spacing."""
    if not labels:
        return 1
    entry = max(text_size(label, _LEGEND_PT)[0] for label in labels) + 4.8 * _LEGEND_PT / 72
    return max(1, min(8, len(labels), int((width_in - 0.2) / entry)))


def _legend_height(rows: int) -> float:
    return rows * 1.7 * _LEGEND_PT / 72 + 0.12 if rows else 0.0


def _object_segments(room: Room) -> list[list[tuple[float, float]]]:
    """The closed outline of each observed object's oriented footprint."""
    return [[*corners, corners[0]] for corners in map(object_corners, room.objects)]


def _star_box(u: float, v: float) -> Box:
    half = _STAR_PT / 72 / 2
    return (u - half, v - half, u + half, v + half)


@dataclass(frozen=True)
class _Panel:
    """A panel's placement: metres ``extent`` (x0, x1, y0, y1) shown on ``width`` x ``height`` inches."""

    extent: tuple[float, float, float, float]
    width: float
    height: float

    def inches(self, x: float, y: float) -> tuple[float, float]:
        x0, x1, y0, y1 = self.extent
        return (x - x0) * self.width / (x1 - x0), (y - y0) * self.height / (y1 - y0)

    def metres(self, u: float, v: float) -> tuple[float, float]:
        x0, x1, y0, y1 = self.extent
        return x0 + u * (x1 - x0) / self.width, y0 + v * (y1 - y0) / self.height


class _CompositionFigure:
    """The axes, images and colour bars of one panel arrangement (``rows`` rows, ``shown`` heatmap columns),
    made once and redrawn for one room after another by ``draw``."""

    def __init__(self, rows: int, shown: int) -> None:
        self.rows = rows
        self.fig = Figure(dpi=DPI)
        FigureCanvasAgg(self.fig)
        ncols = shown + 3
        self.axes = [[self.fig.add_axes((0.0, 0.0, 1.0, 1.0)) for _ in range(ncols)] for _ in range(rows)]
        empty = np.zeros((1, 1))
        gradient = np.linspace(0.0, 1.0, 256)[:, None]
        self.heat: list[list[AxesImage]] = []
        self.bars: list[list[Axes]] = []
        for r in range(rows):
            images, bars = [], []
            for k in range(shown):
                images.append(self.axes[r][k].imshow(empty, origin="lower", cmap="magma", interpolation="nearest"))
                bar = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))
                bar.imshow(gradient, origin="lower", cmap="magma", aspect="auto", extent=(0, 1, 0, 1), vmin=0, vmax=1)
                bar.xaxis.set_major_locator(NullLocator())
                bar.yaxis.tick_right()
                bar.tick_params(labelsize=_TICK_PT, length=2, pad=1.5)
                bars.append(bar)
            self.heat.append(images)
            self.bars.append(bars)
        rgb = np.ones((1, 1, 3))
        self.steps = [[self.axes[r][shown + k].imshow(rgb, origin="lower", interpolation="nearest") for k in range(2)]
                      for r in range(rows)]  # fmt: skip
        self.overlay = self.axes[1][-1].imshow(rgb, origin="lower", interpolation="nearest", alpha=0.45)
        self.outlines = [LineCollection([], colors=OBJECT_COLOUR, linewidths=1.2) for _ in range(2)]
        for r, outline in enumerate(self.outlines):
            self.axes[r][-1].add_collection(outline)
        self.footprints = LineCollection([], colors=BLIND_COLOUR, linewidths=1.6)
        self.axes[1][-1].add_collection(self.footprints)
        (self.stars,) = self.axes[1][-1].plot([], [], "*", color=BLIND_COLOUR, markersize=_STAR_PT, markeredgecolor="k")
        for r, row in enumerate(self.axes):
            for k, ax in enumerate(row):
                if k:
                    ax.yaxis.set_major_locator(NullLocator())
                if r < rows - 1:
                    ax.xaxis.set_major_locator(NullLocator())
                ax.tick_params(labelsize=_TICK_PT, length=2.5, pad=2)
        if rows > 2:
            self.axes[2][-1].set_axis_off()
        for ax in self.fig.axes:  # no axis labels: placed by hand, matplotlib does not measure the tick labels for them
            ax.xaxis.set_label_coords(0.5, 0.0)
            ax.yaxis.set_label_coords(0.0, 0.5)
        self.row_names = [self.fig.text(0, 0, name, rotation=90, ha="center", va="center", multialignment="center",
                                        fontsize=_ROW_PT) for name in _ROW_NAMES[:rows]]  # fmt: skip
        self.title = self.fig.text(0.5, 1.0, "", ha="center", va="top", fontsize=10)
        self.added: list[Artist] = []
        """This room's labels and legend, removed before the next room is drawn."""

    def draw(
        self,
        room: Room,
        maps: Sequence[NDArray[np.floating]],
        shown: Sequence[int],
        steps: Sequence[Sequence[tuple[str, NDArray[np.int64]]]],
        colours: dict[int, tuple[float, float, float]],
        classes: Sequence[str],
        title: str,
    ) -> None:
        """Draw one room: ``maps`` are the rows' heatmap stacks ``[C, S, S]``, ``steps`` their layouts."""
        for artist in self.added:
            artist.remove()
        self.added = []
        (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
        x1, y1 = max(x1, x0 + 1e-3), max(y1, y0 + 1e-3)
        extent = (x0, x1, y0, y1)
        w, h = panel_size(x1 - x0, y1 - y0)
        panel = _Panel(extent, w, h)
        heat_titles = [classes[c].replace("_", " ") for c in shown]
        other_titles = [[label for label, _ in row] for row in zip(*steps, strict=True)]
        other_titles.append(["observed objects", "placed blind nodes"])
        widths = [max(w + _BAR_IN, text_size(t, _TITLE_PT)[0] + _BAR_IN) for t in heat_titles]
        widths += [max(w, *(text_size(t, _TITLE_PT)[0] for t in titles)) for titles in other_titles]
        width = _LEFT_IN + sum(widths) + _COL_GAP_IN * (len(widths) - 1) + _RIGHT_IN
        legend = [(classes[c].replace("_", " "), colour) for c, colour in colours.items()]
        ncol = _legend_columns([label for label, _ in legend], width)
        legend_rows = math.ceil(len(legend) / ncol)
        height = _TOP_IN + self.rows * h + (self.rows - 1) * _ROW_GAP_IN + _TICKS_IN + _legend_height(legend_rows)
        self.fig.set_size_inches(width, height)

        left = _LEFT_IN
        for k, col in enumerate(widths):
            used = w + (_BAR_IN if k < len(shown) else 0.0)
            x = left + (col - used) / 2
            for r in range(self.rows):
                y = height - _TOP_IN - h - r * (h + _ROW_GAP_IN)
                self.axes[r][k].set_position((x / width, y / height, w / width, h / height))
                if k < len(shown):
                    self.bars[r][k].set_position(((x + w + 0.06) / width, y / height, 0.09 / width, h / height))
            left += col + _COL_GAP_IN
        for r, name in enumerate(self.row_names):
            name.set_position((0.16 / width, (height - _TOP_IN - h / 2 - r * (h + _ROW_GAP_IN)) / height))
        self.title.set_position((0.5, 1 - 0.1 / height))
        self.title.set_text(title)

        for r, row_maps in enumerate(maps):
            for k, c in enumerate(shown):
                peak = max(1e-6, float(row_maps[c].max()))
                image = self.heat[r][k]
                image.set_data(row_maps[c])
                image.set_extent(extent)
                image.set_clim(0.0, peak)
                self.bars[r][k].set_yticks([0, 1], ["0", f"{peak:.2f}"])
                self.axes[r][k].set_title(heat_titles[k], fontsize=_TITLE_PT, pad=_TITLE_PAD_PT, y=1.0)
            for k, (label, values) in enumerate(steps[r]):
                self.steps[r][k].set_data(_layout_image(values, colours))
                self.steps[r][k].set_extent(extent)
                self.axes[r][len(shown) + k].set_title(label, fontsize=_TITLE_PT, pad=_TITLE_PAD_PT, y=1.0)
        for r in range(min(2, self.rows)):
            self.axes[r][-1].set_title(other_titles[-1][r], fontsize=_TITLE_PT, pad=_TITLE_PAD_PT, y=1.0)
        self.overlay.set_data(_layout_image(steps[1][1][1], colours))
        self.overlay.set_extent(extent)
        segments = _object_segments(room)
        for outline in self.outlines:
            outline.set_segments(segments)
        self._object_labels(room, panel)
        self._blind_nodes(room, panel)

        ticks_x = MaxNLocator(max(1, min(4, int(w / 0.42))))
        ticks_y = MaxNLocator(max(1, min(4, int(h / 0.3))))
        for r, row in enumerate(self.axes):
            for k, ax in enumerate(row):
                ax.set_xlim(x0, x1)
                ax.set_ylim(y0, y1)
                if r == self.rows - 1:
                    ax.xaxis.set_major_locator(ticks_x)
                if k == 0:
                    ax.yaxis.set_major_locator(ticks_y)
        if legend:
            handles = [Patch(color=colour, label=label) for label, colour in legend]
            anchor = (0.5, 0.04 / height)
            self.added.append(self.fig.legend(handles=handles, loc="lower center", bbox_to_anchor=anchor, ncol=ncol,
                                              fontsize=_LEGEND_PT, frameon=False))  # fmt: skip

    def _object_labels(self, room: Room, panel: _Panel) -> None:
        """Observed objects' labels on the input row, at their centres (moved inside the panel at its edge);
        one that would overlap a label already drawn is left out."""
        ax = self.axes[0][-1]
        taken: list[Box] = []
        bounds = (0.0, 0.0, panel.width, panel.height)
        for obj in room.objects:
            u, v = panel.inches(obj.position[0], obj.position[1])
            tw, th = text_size(obj.label, _OBJECT_PT)
            centred = (u - tw / 2, v - th / 2, u + tw / 2, v + th / 2)
            box = first_free([centred, move_inside(centred, bounds)], taken, bounds)
            if box is not None:
                taken.append(box)
                x, y = panel.metres((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
                self.added.append(ax.text(x, y, obj.label, fontsize=_OBJECT_PT, ha="center", va="center",
                                          path_effects=OUTLINE))  # fmt: skip

    def _blind_nodes(self, room: Room, panel: _Panel) -> None:
        """Placed blind nodes as stars, each labelled beside it (or a little farther) where the label fits the
        panel and overlaps no label already drawn and, where it can, no other star; else it is left out."""
        ax = self.axes[1][-1]
        placed = [(b.label, b.position) for b in room.blind if b.position is not None]
        self.footprints.set_segments(
            [[*corners, corners[0]] for corners in (object_corners(b) for b in room.blind if b.position is not None)]
        )
        self.stars.set_data([p[0] for _, p in placed], [p[1] for _, p in placed])
        points = [panel.inches(p[0], p[1]) for _, p in placed]
        stars = [_star_box(u, v) for u, v in points]
        labels: list[Box] = []
        bounds = (0.0, 0.0, panel.width, panel.height)
        for (label, _), (u, v), star in zip(placed, points, stars, strict=True):
            tw, th = text_size(label, _BLIND_PT)
            candidates = beside(u, v, tw, th, _STAR_PT / 72 / 2, 0.02)
            box = first_free(candidates, stars + labels, bounds) or first_free(candidates, [star, *labels], bounds)
            if box is not None:
                labels.append(box)
                x, y = panel.metres(box[0], box[1])
                self.added.append(ax.text(x, y, label, fontsize=_BLIND_PT, color="#006000", ha="left",
                                          va="bottom", path_effects=OUTLINE))  # fmt: skip


_KEPT = threading.local()


def _composition_figure(rows: int, shown: int, reuse: bool) -> _CompositionFigure:
    """The figure of this panel arrangement kept by this thread (made on first use), or a new one."""
    if not reuse:
        return _CompositionFigure(rows, shown)
    kept: dict[tuple[int, int], _CompositionFigure] = _KEPT.__dict__.setdefault("figures", {})
    key = (rows, shown)
    figure = kept.pop(key, None) or _CompositionFigure(rows, shown)
    kept[key] = figure  # the most recently used last
    while len(kept) > _MAX_FIGURES:
        kept.pop(next(iter(kept)))
    return figure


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
    reuse: bool = True,
    presence: NDArray[np.floating] | None = None,
) -> Path:
    """One room as in the paper's Fig. 3: rows input / predicted / ground truth (when given); columns
    the heatmaps ``[C, S, S]`` of the classes present (each panel scaled to its own max, its colour bar
    from 0 to it), then the argmax layout, the thresholded layout, and the observed objects (outlines, input
    row) or the placed blind nodes (their oriented footprints and a star at the centre, predicted row) over
    the layout. The predicted layouts take part only the classes the room holds: observed, blind, or of a
    ``presence`` ``[C]`` (P(an unseen one is in the room)) of at least ``SHOWN_PRESENCE``. ``reuse``: draw on
    the figure this thread kept for the same panel arrangement (the same pixels as a new figure, about twice
    as fast)."""
    grid = predicted.shape[-1]
    observed = observed_occupancy(room, grid, classes) if observed is None else observed
    maps = [observed, predicted] + ([truth] if truth is not None else [])
    shown = shown_classes(room, maps, classes, max_classes)
    held = room_classes(room, classes, presence)
    steps = [_layout_steps(m if r != 1 else np.where(held[:, None, None], m, 0.0), threshold)
             for r, m in enumerate(maps)]  # fmt: skip
    used = {int(v) for row in steps for _, values in row for v in np.unique(values) if v != EMPTY}
    colours = class_colours([c for c in shown if c in used] + sorted(used - set(shown)))
    title = title or f"room {room.id}" + (f" ({room.type})" if room.type else "")
    figure = _composition_figure(len(maps), len(shown), reuse)
    figure.draw(room, maps, shown, steps, colours, classes, title)
    return save_figure(figure.fig, path)


def plot_completed_floorplan(scene: SceneGraph, path: str | Path, title: str | None = None) -> Path:
    """The completed building top-down (Fig. 4): ``figures.floorplan.plot_floorplan``."""
    path = Path(path)
    plot_floorplan(scene, path, title=title or f"completed BSG {scene.id}")
    return path
