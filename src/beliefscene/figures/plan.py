"""The building search on the floor plan: rooms shaded by P(target in room), doors, the path and its waypoints."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from beliefscene.core.files import atomic_save_figure
from beliefscene.core.scene import SceneGraph, Vec3
from beliefscene.navigation.search import SearchPlan
from beliefscene.navigation.travel import LEVEL_TOLERANCE_M, TravelModel

NUMBERED = 12
"""The first waypoints carry their visiting number."""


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
    """Write the plan figure (PNG): one panel per level; the colour bar reads P(target in room)."""
    travel = TravelModel(scene, result.connectivity)
    levels = sorted({room.level for room in scene.rooms})
    fig, axes = plt.subplots(1, len(levels), figsize=(7.5 * len(levels), 7.0), squeeze=False)
    shades = plt.get_cmap("Blues")
    top = max(max(result.room_probabilities.values(), default=0.0), 1e-9)
    norm = Normalize(0.0, top)
    order = plt.get_cmap("plasma")
    count = max(len(result.plan.waypoints), 1)
    legs = _route(scene, travel, result)
    for ax, level in zip(axes[0], levels, strict=True):
        rooms = [room for room in scene.rooms if room.level == level]
        for room in rooms:
            (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
            p = result.room_probabilities.get(room.id, 0.0)
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc=shades(norm(p) * 0.85), ec="black", lw=1.2, zorder=1))
            ax.text(x0 + 0.08, y1 - 0.08, f"{room.id} {room.type or ''}\n{p:.2f}", ha="left", va="top", fontsize=7,
                    zorder=5, bbox={"fc": "white", "ec": "none", "alpha": 0.7, "pad": 1})  # fmt: skip
        ids = {room.id for room in rooms}
        for portal in result.connectivity.portals:
            for end, room_id in zip(portal.ends, portal.rooms, strict=True):
                if room_id in ids:
                    marker = "^" if portal.kind == "stairs" else "s"
                    ax.plot(end[0], end[1], marker, ms=5, mfc="#8c564b", mec="white", mew=0.5, zorder=3)
        for leg_level, points, i in legs:
            if leg_level == level:
                xs, ys = [p[0] for p in points], [p[1] for p in points]
                ax.plot(xs, ys, "-", color=order(i / count), lw=1.6, alpha=0.9, zorder=4)
        for i, waypoint in enumerate(result.plan.waypoints):
            if scene.room(waypoint.room).level != level:
                continue
            x, y = waypoint.position[0], waypoint.position[1]
            ax.plot(x, y, "o", ms=6, mfc=order(i / count), mec="black", mew=0.5, zorder=6)
            if i < NUMBERED:
                ax.annotate(str(i + 1), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=8, zorder=7,
                            fontweight="bold")  # fmt: skip
        if scene.room(result.start_room).level == level:
            ax.plot(result.start[0], result.start[1], "*", ms=16, mfc="#2ca02c", mec="black", zorder=8)
        xs = [v for room in rooms for v in (room.bounds.min[0], room.bounds.max[0])]
        ys = [v for room in rooms for v in (room.bounds.min[1], room.bounds.max[1])]
        ax.set_xlim(min(xs) - 0.5, max(xs) + 0.5)
        ax.set_ylim(min(ys) - 0.5, max(ys) + 0.5)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"level {level}", fontsize=10)
        bar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=shades), ax=ax, shrink=0.7, pad=0.02)
        bar.set_label(f"P({result.target} in room)")
    handles = [
        Line2D([], [], marker="*", ls="", ms=12, mfc="#2ca02c", mec="black", label="start"),
        Line2D([], [], marker="o", ls="-", color=order(0.1), mec="black", label="waypoints (colour: visiting order)"),
        Line2D([], [], marker="s", ls="", mfc="#8c564b", mec="white", label="doors / passages"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, frameon=False, fontsize=9)
    found = (
        "observed in the graph"
        if result.observed
        else f"expected distance until found {result.plan.expected_distance:.1f} m"
    )
    fig.suptitle(f"search for {result.target!r} ({result.target_class}) in {scene.id}: {found}", fontsize=11)
    fig.tight_layout(rect=(0, 0.05, 1, 0.95))
    out = atomic_save_figure(fig, path)
    plt.close(fig)
    return out
