"""Interactive 3D Belief Scene Graph (the paper's Fig. 5) as one self-contained HTML file (plotly).

Layers from the top: the building node, the room nodes, the objects at their 3D positions with the
placed blind nodes in their own colour, and on each room's floor the heatmap of a Semantic of Interest
(SoI) and of its Most Related Semantic (MRS) drawn as voxels (boxes as tall as the probability).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from numpy.typing import NDArray

from beliefscene.core.files import atomic_write_text
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.labels import CLASSES, map_label
from beliefscene.core.scene import Room, SceneGraph

BUILDING_COLOUR = "#0018ec"
ROOM_COLOUR = "#ff0000"
OBJECT_COLOUR = "#ff8000"
BLIND_COLOUR = "#00cc00"
VOXEL_MIN_FRACTION = 0.15
"""Cells under this fraction of the map's peak get no voxel (keeps the figure readable)."""
VOXEL_HEIGHT_M = 0.6
"""Height of the voxel of a cell at the map's peak."""


def soi_class(room: Room, scene: SceneGraph, classes: Sequence[str], focus: str | None = None) -> int | None:
    """The Semantic of Interest of a room: ``focus``, else the class of its first blind node, else the
    scene's first blind class (None when there is none)."""
    index = {name: i for i, name in enumerate(classes)}
    candidates = [focus] if focus else [b.label for b in room.blind] + [b.label for r in scene.rooms for b in r.blind]
    for label in candidates:
        c = map_label(label) if label else None
        if c in index:
            return index[c]
    return None


def most_related_class(room: Room, maps: NDArray[np.floating], soi: int, classes: Sequence[str]) -> int | None:
    """The MRS of ``soi`` in a room: the observed class (else any class with mass) whose predicted
    heatmap ``[S, S]`` is most similar to the SoI's (cosine similarity over cells)."""
    index = {name: i for i, name in enumerate(classes)}
    observed = {index[c] for o in room.objects if (c := o.class_name) in index} - {soi}
    pool = sorted(observed) or [c for c in range(len(classes)) if c != soi and maps[c].max() > 0]
    if not pool:
        return None
    target = maps[soi].ravel().astype(np.float64)
    flat = maps[pool].reshape(len(pool), -1).astype(np.float64)
    sims = flat @ target / (np.linalg.norm(flat, axis=1) * np.linalg.norm(target) + 1e-12)
    return pool[int(np.argmax(sims))]


def voxel_mesh(
    room: Room, values: NDArray[np.floating], scale: float = 1.0, height: float = VOXEL_HEIGHT_M
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
    """Boxes on the room floor for one heatmap ``[S, S]``: vertices ``[8k, 3]``, triangles ``[12k, 3]``
    and the per-vertex value ``[8k]``; ``scale`` shrinks each box's footprint within its cell."""
    grid = values.shape[0]
    peak = float(values.max())
    if peak <= 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0)
    xs, ys = cell_centres(room.bounds, grid)
    hx = (room.bounds.max[0] - room.bounds.min[0]) / grid / 2 * scale
    hy = (room.bounds.max[1] - room.bounds.min[1]) / grid / 2 * scale
    floor = room.bounds.min[2]
    rows, cols = np.nonzero(values >= VOXEL_MIN_FRACTION * peak)
    corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]])
    faces = np.array(
        [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
         [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]]
    )  # fmt: skip
    verts, tris, vals = [], [], []
    for k, (r, c) in enumerate(zip(rows, cols, strict=True)):
        p = float(values[r, c])
        top = 0.02 + height * p / peak
        verts.append(
            np.column_stack([xs[c] + corners[:, 0] * hx, ys[r] + corners[:, 1] * hy, floor + corners[:, 2] * top])
        )
        tris.append(faces + 8 * k)
        vals.append(np.full(8, p))
    return np.concatenate(verts), np.concatenate(tris), np.concatenate(vals)


def _lines(segments: Sequence[tuple[Sequence[float], Sequence[float]]]) -> tuple[list[float | None], ...]:
    """Segments -> x, y, z lists separated by None (one Scatter3d trace)."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    zs: list[float | None] = []
    for a, b in segments:
        xs += [a[0], b[0], None]
        ys += [a[1], b[1], None]
        zs += [a[2], b[2], None]
    return xs, ys, zs


def _room_centre(room: Room, z: float) -> tuple[float, float, float]:
    return ((room.bounds.min[0] + room.bounds.max[0]) / 2, (room.bounds.min[1] + room.bounds.max[1]) / 2, z)


def scene_figure(
    scene: SceneGraph, heatmaps: NDArray[np.floating], classes: Sequence[str] = CLASSES, focus: str | None = None
) -> go.Figure:
    """The plotly figure of ``plot_scene3d``; ``heatmaps`` ``[rooms, C, S, S]`` in scene room order."""
    lo = np.min([r.bounds.min for r in scene.rooms], axis=0)
    hi = np.max([r.bounds.max for r in scene.rooms], axis=0)
    gap = max(2.0, 0.25 * float(max(hi[0] - lo[0], hi[1] - lo[1])))  # layer spacing, metres
    z_room, z_building = float(hi[2]) + gap, float(hi[2]) + 2 * gap
    building = (float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2, z_building)
    centres = {room.id: _room_centre(room, z_room) for room in scene.rooms}
    fig = go.Figure()
    # floors, edges
    outline: list[tuple[Sequence[float], Sequence[float]]] = []
    for room in scene.rooms:
        (x0, y0, z0), (x1, y1, _) = room.bounds.min, room.bounds.max
        ring = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z0)]
        outline += list(itertools.pairwise(ring))
    fig.add_trace(_line_trace(outline, "room floors", "#999999", 2))
    fig.add_trace(_line_trace([(building, c) for c in centres.values()], "building-room", BUILDING_COLOUR, 3))
    fig.add_trace(
        _line_trace([(centres[a], centres[b]) for a, b in scene.edges if a in centres], "room-room", ROOM_COLOUR, 4)
    )
    obj_edges = [(centres[r.id], o.position) for r in scene.rooms for o in r.objects]
    fig.add_trace(_line_trace(obj_edges, "room-object", OBJECT_COLOUR, 1))
    blind = [(r, b) for r in scene.rooms for b in r.blind if b.position is not None]
    fig.add_trace(_line_trace([(centres[r.id], b.position) for r, b in blind], "room-blind", BLIND_COLOUR, 2))  # type: ignore[misc]
    # voxels
    for i, room in enumerate(scene.rooms):
        soi = soi_class(room, scene, classes, focus)
        if soi is None:
            continue
        mrs = most_related_class(room, heatmaps[i], soi, classes)
        layers = [(soi, "Greens", 0.6, 1.0)] + ([(mrs, "Oranges", 0.8, 0.5)] if mrs is not None else [])
        for c, scale, opacity, size in layers:
            verts, tris, vals = voxel_mesh(room, heatmaps[i, c], scale=size)
            if not len(verts):
                continue
            kind = "SoI" if c == soi else "MRS"
            fig.add_trace(
                go.Mesh3d(
                    x=verts[:, 0], y=verts[:, 1], z=verts[:, 2], i=tris[:, 0], j=tris[:, 1], k=tris[:, 2],
                    intensity=vals, colorscale=scale, cmin=0.0, cmax=max(0.05, float(heatmaps[i, c].max())),
                    opacity=opacity, showscale=False, flatshading=True, hoverinfo="name",
                    name=f"{room.id}: {kind} {classes[c]} heatmap", showlegend=True,
                )
            )  # fmt: skip
    # nodes
    fig.add_trace(
        go.Scatter3d(
            x=[building[0]], y=[building[1]], z=[building[2]], mode="markers+text", text=[scene.id],
            marker={"size": 14, "color": BUILDING_COLOUR, "symbol": "square"}, name="building",
        )
    )  # fmt: skip
    rooms = list(centres.items())
    fig.add_trace(
        go.Scatter3d(
            x=[c[0] for _, c in rooms], y=[c[1] for _, c in rooms], z=[c[2] for _, c in rooms],
            mode="markers+text", text=[r.id + (f" ({r.type})" if r.type else "") for r in scene.rooms],
            marker={"size": 9, "color": ROOM_COLOUR}, name="rooms",
        )
    )  # fmt: skip
    objs = [o for r in scene.rooms for o in r.objects]
    fig.add_trace(
        go.Scatter3d(
            x=[o.position[0] for o in objs], y=[o.position[1] for o in objs], z=[o.position[2] for o in objs],
            mode="markers", text=[f"{o.id}: {o.label}" for o in objs], hoverinfo="text",
            marker={"size": 5, "color": OBJECT_COLOUR, "symbol": "square"}, name="objects",
        )
    )  # fmt: skip
    fig.add_trace(
        go.Scatter3d(
            x=[b.position[0] for _, b in blind], y=[b.position[1] for _, b in blind],  # type: ignore[index]
            z=[b.position[2] for _, b in blind], mode="markers+text",  # type: ignore[index]
            text=[b.label for _, b in blind],
            hovertext=[f"blind {b.label} p={b.probability} cell={b.cell}" for _, b in blind], hoverinfo="text",
            marker={"size": 7, "color": BLIND_COLOUR, "symbol": "diamond"}, name="blind nodes",
        )
    )  # fmt: skip
    fig.update_layout(
        title=f"Belief Scene Graph {scene.id}: building, rooms, objects, blind nodes, heatmap voxels",
        scene={"aspectmode": "data", "xaxis_title": "x (m)", "yaxis_title": "y (m)", "zaxis_title": "z (m)"},
        legend={"itemsizing": "constant"},
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
    )
    return fig


def _line_trace(
    segments: Sequence[tuple[Sequence[float], Sequence[float]]], name: str, colour: str, width: int
) -> go.Scatter3d:
    xs, ys, zs = _lines(segments)
    return go.Scatter3d(
        x=xs, y=ys, z=zs, mode="lines", line={"color": colour, "width": width}, name=name, hoverinfo="skip"
    )


def plot_scene3d(
    scene: SceneGraph,
    heatmaps: NDArray[np.floating],
    path: str | Path,
    classes: Sequence[str] = CLASSES,
    focus: str | None = None,
) -> Path:
    """Write the interactive 3D BSG as one self-contained HTML file (plotly.js embedded, no CDN).

    ``focus`` names the SoI class for every room; by default each room shows the class of its first
    blind node, plus the MRS (``most_related_class``)."""
    path = Path(path)
    html = scene_figure(scene, heatmaps, classes, focus).to_html(include_plotlyjs=True, full_html=True)
    atomic_write_text(path, html)
    return path
