"""The building search on the floor plan: rooms shaded by P(target in room), doors, the path and its waypoints;
rooms no path reaches from the start hatched grey.

Laid out like the floor plan (``figures.floorplan``): one panel per level at one scale in inches per metre,
side by side or stacked, so that labels are placed where their estimated boxes overlap no other label (room
names first, then the waypoints' numbers), or left out. One colour bar serves every panel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from beliefscene.core.files import atomic_save_figure
from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.figures.floorplan import DPI, PNG, LevelPanel, PanelLabels, level_panels, panel_grid, style_panel
from beliefscene.figures.text import OUTLINE, beside, square
from beliefscene.navigation.search import SearchPlan
from beliefscene.navigation.travel import LEVEL_TOLERANCE_M, TravelModel

NUMBERED = 12
"""The first waypoints carry their visiting number."""

_UNREACHABLE, _HATCH = "#d9d9d9", "////"
"""Fill and hatch of the rooms no path reaches."""
_GAP_IN, _TOP_IN, _BAR_IN, _LEGEND_IN = 0.15, 0.35, 1.0, 0.35
_ROOM_PT, _NUMBER_PT, _MARKER_PT = 6.5, 6.5, 5.0


def _level_of(z: float, floors: dict[int, float]) -> int:
    """The level of a point at height ``z`` (metres): the highest whose floor lies at most
    ``LEVEL_TOLERANCE_M`` above it (else the lowest), as ``TravelModel.room_at`` decides."""
    below = [level for level, floor in sorted(floors.items()) if floor <= z + LEVEL_TOLERANCE_M]
    return below[-1] if below else min(floors)


def _route(scene: SceneGraph, travel: TravelModel, result: SearchPlan) -> list[tuple[int, list[Vec3], int]]:
    """The walked polylines between consecutive stops (start, then each waypoint), cut where they change
    level (the flight of stairs is not drawn): (level, polyline, index of the waypoint the leg reaches)."""
    levels = sorted({room.level for room in scene.rooms})
    floors = {v: float(np.median([r.bounds.min[2] for r in scene.rooms if r.level == v])) for v in levels}
    pieces: list[tuple[int, list[Vec3], int]] = []
    here, room = result.start, result.start_room
    for i, waypoint in enumerate(result.plan.waypoints):
        for point in travel.path(here, room, waypoint.position, waypoint.room):
            level = _level_of(point[2], floors)
            if pieces and pieces[-1][0] == level and pieces[-1][2] == i:
                pieces[-1][1].append(point)
            else:
                pieces.append((level, [point], i))
        here, room = waypoint.position, waypoint.room
    return pieces


def plot_plan(scene: SceneGraph, result: SearchPlan, path: str | Path) -> Path:
    """Write the plan figure (PNG, atomically): one panel per level; the colour bar reads P(target in room)."""
    fig = plan_figure(scene, result)
    return atomic_save_figure(fig, path, dpi=DPI, pil_kwargs=PNG)


def plan_figure(scene: SceneGraph, result: SearchPlan) -> Figure:
    """The plan figure: rooms shaded by P(target in room) with their names, the doors and stairs, the walked
    path coloured by visiting order, the first ``NUMBERED`` waypoints numbered, the start as a star."""
    travel = TravelModel(scene, result.connectivity)
    panels = level_panels(scene)
    grid = panel_grid(panels, gap=_GAP_IN)
    plan_w, plan_h = grid.size
    width, height = plan_w + _BAR_IN, _TOP_IN + plan_h + _LEGEND_IN

    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    top = max(result.room_probabilities.values(), default=0.0) if result.informed else 1.0  # even: pale, not dark
    norm = Normalize(0.0, max(top, 1e-9))
    legs = _route(scene, travel, result)
    for panel, rect in zip(panels, grid.rects(0.0, height - _TOP_IN, (width, height)), strict=True):
        ax = fig.add_axes(rect)
        _draw_level(ax, scene, result, panel, grid.scale, legs, norm)
        style_panel(ax, panel, grid.titled)
    bar_ax = fig.add_axes(((plan_w + 0.1) / width, (height - _TOP_IN - plan_h * 0.8) / height, 0.12 / width,
                           plan_h * 0.6 / height))  # fmt: skip
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=colormaps["Blues"]), cax=bar_ax)
    bar.set_label(f"P({result.target} in room)", fontsize=7)
    bar.ax.tick_params(labelsize=6)
    order = colormaps["plasma"]
    handles: list[Artist] = [
        Line2D([], [], marker="*", ls="", ms=10, mfc="#2ca02c", mec="black", label="start"),
        Line2D(
            [], [], marker="o", ls="-", color=order(0.1), mec="black", ms=4, label="waypoints (colour: visiting order)"
        ),
        Line2D([], [], marker="s", ls="", ms=5, mfc="#8c564b", mec="white", label="door / passage"),
        Line2D([], [], marker="^", ls="", ms=5, mfc="#8c564b", mec="white", label="stairs"),
    ]
    if result.plan.unreachable:
        handles.append(Rectangle((0, 0), 1, 1, fc=_UNREACHABLE, ec="black", hatch=_HATCH, label="unreachable"))
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.02 / height), ncol=len(handles),
               frameon=False, fontsize=7)  # fmt: skip
    found = (
        "observed in the graph"
        if result.observed
        else f"expected distance until found {result.plan.expected_distance:.1f} m"
    )
    if not result.informed:
        found += " (uninformed sweep: nothing reads the target)"
    if result.plan.unreachable and not result.observed:
        found += f" for the reachable part (P = {result.reachable_probability:.2f})"
    title = f"search for {result.target!r} ({result.target_class}) in {scene.id}: {found}"
    fig.text(0.5, 1 - 0.08 / height, title, ha="center", va="top", fontsize=9)
    return fig


def _draw_level(
    ax: Axes,
    scene: SceneGraph,
    result: SearchPlan,
    panel: LevelPanel,
    scale: float,
    legs: list[tuple[int, list[Vec3], int]],
    norm: Normalize,
) -> None:
    shades, order = colormaps["Blues"], colormaps["plasma"]
    count = max(len(result.plan.waypoints), 1)
    ids = {room.id for room in panel.rooms}
    unreachable = set(result.plan.unreachable)
    marker = _MARKER_PT / 72 / scale / 2  # half a waypoint marker, metres
    spots = [(i, w) for i, w in enumerate(result.plan.waypoints) if w.room in ids]
    start_here = result.start_room in ids
    reserved = [square(w.position[0], w.position[1], marker) for _, w in spots]
    if start_here:
        reserved.append(square(result.start[0], result.start[1], 2.2 * marker))
    text = PanelLabels(ax, scale, panel.extent, reserved)
    for room in panel.rooms:
        (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
        p = result.room_probabilities.get(room.id, 0.0)
        if room.id in unreachable:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc=_UNREACHABLE, ec="black", lw=1.0, hatch=_HATCH,
                                   zorder=1))  # fmt: skip
        else:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc=shades(norm(p) * 0.85), ec="black", lw=1.0, zorder=1))
        pad = 0.04 / scale
        found = text.in_corner((f"{room.type or room.id} {p:.2f}", f"{p:.2f}"), _ROOM_PT, (x0, y0, x1, y1), pad)
        if found is not None:
            corner, name = found
            ax.text(corner[0] + pad, corner[3] - pad, name, fontsize=_ROOM_PT, weight="bold", ha="left", va="top",
                    zorder=7, path_effects=OUTLINE)  # fmt: skip
    portals = [(end, portal.kind) for portal in result.connectivity.portals
               for end, room_id in zip(portal.ends, portal.rooms, strict=True) if room_id in ids]  # fmt: skip
    for stairs, symbol in ((True, "^"), (False, "s")):
        ends = [end for end, kind in portals if (kind == "stairs") == stairs]
        if ends:
            ax.plot([e[0] for e in ends], [e[1] for e in ends], symbol, ms=5, mfc="#8c564b", mec="white", mew=0.5,
                    ls="none", zorder=3)  # fmt: skip
    lines = [[(p[0], p[1]) for p in points] for level, points, _ in legs if level == panel.level]
    colours = [order(i / count) for level, _, i in legs if level == panel.level]
    if lines:
        ax.add_collection(LineCollection(lines, colors=colours, linewidths=1.4, alpha=0.9, zorder=4))
    if spots:
        xs = [w.position[0] for _, w in spots]
        ys = [w.position[1] for _, w in spots]
        ax.scatter(xs, ys, s=_MARKER_PT**2, c=[order(i / count) for i, _ in spots], edgecolors="black",
                   linewidths=0.5, zorder=6)  # fmt: skip
    for i, waypoint in spots:
        if i >= NUMBERED:
            continue
        x, y = waypoint.position[0], waypoint.position[1]
        w, h = text.size(str(i + 1), _NUMBER_PT, bold=True)
        box = text.place(beside(x, y, w, h, marker, 0.02 / scale), own=square(x, y, marker))
        if box is not None:
            ax.text(box[0], box[1], str(i + 1), fontsize=_NUMBER_PT, weight="bold", ha="left", va="bottom", zorder=7,
                    path_effects=OUTLINE)  # fmt: skip
    if start_here:
        ax.plot(result.start[0], result.start[1], "*", ms=12, mfc="#2ca02c", mec="black", zorder=8)
