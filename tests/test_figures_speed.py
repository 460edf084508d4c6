"""Issue 21: the figures got faster (a kept figure per panel arrangement, text sizes estimated instead of
measured) and must stay readable: the same pixels as a new figure, a colour bar on every heatmap panel,
objects as outlines, no two texts overlapping. No timings here: ``benchmarks/bench_figures.py`` times them."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.image import imread
from matplotlib.text import Text
from matplotlib.transforms import Bbox

from beliefscene.composition.compose import compose_scene
from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.labels import CLASS_INDEX, CLASSES
from beliefscene.core.scene import BlindNode, Bounds, ObjectNode, Room, SceneGraph
from beliefscene.figures import layout
from beliefscene.figures.floorplan import floorplan_figure
from beliefscene.figures.text import beside, first_free, move_inside, overlaps, text_size

C, S = len(CLASSES), 8


def _crowded_scene() -> tuple[SceneGraph, np.ndarray]:
    """A dining room with a table, six chairs and five blind nodes close together; a long hallway next to it."""
    chairs = tuple(
        ObjectNode(f"c{i}", "chair", (1.0 + 0.5 * (i % 3), 1.0 + 1.2 * (i // 3), 0.4), (0.4, 0.4, 0.8), yaw=0.3 * i)
        for i in range(6)
    )
    table = ObjectNode("t", "dining_table", (1.5, 1.6, 0.4), (1.4, 0.8, 0.75))
    blind = tuple(BlindNode(label) for label in ("plant", "lamp", "chair", "chair", "picture"))
    dining = Bounds((0.0, 0.0, 0.0), (3.0, 3.2, 2.5))
    rooms = (
        Room("Dining_1", dining, "dining_room", objects=(table, *chairs), blind=blind),
        Room("h", Bounds((3.0, 0.0, 0.0), (9.0, 1.0, 2.5)), "hallway", blind=(BlindNode("door"),)),
    )
    maps = np.zeros((2, C, S, S), np.float32)
    for k, name in enumerate(("plant", "lamp", "chair", "picture", "door")):
        maps[:, CLASS_INDEX[name], k : k + 2, 2 : 5 + k % 3] = 0.3 + 0.1 * k
    return compose_scene(SceneGraph("b", rooms, edges=(("Dining_1", "h"),)), maps), maps


def _drawn_texts(fig: Figure) -> list[tuple[Text, Bbox]]:
    """Every text the figure draws (tick labels within the view only) and its extent in pixels."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    texts: list[Text] = list(fig.texts)
    for legend in fig.legends:
        texts += legend.get_texts()
    for ax in fig.axes:
        texts += [*ax.texts, ax.title, ax.xaxis.label, ax.yaxis.label]
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks():
                if ax.axison and lo - 1e-9 <= tick.get_loc() <= hi + 1e-9:
                    texts += [label for label in (tick.label1, tick.label2) if label.get_visible()]
    return [(t, t.get_window_extent(renderer)) for t in texts if t.get_visible() and t.get_text().strip()]


def _overlapping(fig: Figure) -> list[tuple[str, str]]:
    drawn = _drawn_texts(fig)
    pairs = []
    for (a, box_a), (b, box_b) in itertools.combinations(drawn, 2):
        w = min(box_a.x1, box_b.x1) - max(box_a.x0, box_b.x0)
        h = min(box_a.y1, box_b.y1) - max(box_a.y0, box_b.y0)
        if w > 0.5 and h > 0.5:
            pairs.append((a.get_text(), b.get_text()))
    return pairs


def _kept(rows: int, shown: int) -> layout._CompositionFigure:
    return layout._composition_figure(rows, shown, reuse=True)


def test_a_kept_figure_draws_the_same_pixels_as_a_new_one(tmp_path: Path) -> None:
    scene, maps = _crowded_scene()
    dining, hallway = scene.rooms
    layout.plot_room_composition(hallway, maps[1], tmp_path / "first.png")
    layout.plot_room_composition(hallway, maps[1], tmp_path / "first.png")  # the same arrangement, kept
    kept = layout.plot_room_composition(dining, maps[0], tmp_path / "kept.png")
    layout.plot_room_composition(hallway, maps[1], tmp_path / "again.png")
    again = layout.plot_room_composition(dining, maps[0], tmp_path / "again2.png")
    new = layout.plot_room_composition(dining, maps[0], tmp_path / "new.png", reuse=False)
    assert np.array_equal(imread(kept), imread(new)) and np.array_equal(imread(again), imread(new))


@pytest.mark.parametrize("truth", [False, True])
def test_composition_figure_is_readable(tmp_path: Path, truth: bool) -> None:
    scene, maps = _crowded_scene()
    room = scene.rooms[0]
    args = {"truth": maps[0] * 0.8} if truth else {}
    layout.plot_room_composition(room, maps[0], tmp_path / "r.png", **args)
    shown = len(layout.shown_classes(room, [maps[0]] * 2, CLASSES, 5))
    figure = _kept(3 if truth else 2, shown)
    assert _overlapping(figure.fig) == []
    # a colour bar from 0 to the panel's peak beside every heatmap panel
    assert [len(bars) for bars in figure.bars] == [shown] * len(figure.bars)
    for images, bars in zip(figure.heat, figure.bars, strict=True):
        for image, bar in zip(images, bars, strict=True):
            assert [t.get_text() for t in bar.get_yticklabels()] == ["0", f"{image.get_clim()[1]:.2f}"]
    # the observed objects as outlines (one closed polyline each), on the input and the predicted row
    outlines = [c for ax in (figure.axes[0][-1], figure.axes[1][-1]) for c in ax.collections]
    assert len(outlines) == 3 and outlines[2] is figure.footprints
    for outline in outlines[:2]:
        assert isinstance(outline, LineCollection) and len(outline.get_segments()) == len(room.objects)
    # and the placed blind nodes' oriented footprints, one closed polyline each
    assert len(figure.footprints.get_segments()) == sum(b.position is not None for b in room.blind)
    # the placed blind nodes drawn as stars, labelled only where a label fits (here: most of them)
    stars = np.asarray(figure.stars.get_xdata())
    assert len(stars) == sum(b.position is not None for b in room.blind) > 0
    assert 0 < len(figure.axes[1][-1].texts) <= len(stars)


def test_floor_plan_is_readable() -> None:
    scene, _ = _crowded_scene()
    fig = floorplan_figure(scene, "t")
    assert _overlapping(fig) == []
    texts = {t.get_text() for ax in fig.axes for t in ax.texts}
    assert "dining_room (Dining_1)" in texts and "chair" in texts


def test_text_size_bounds_the_drawn_text() -> None:
    """The estimate is never smaller than the drawn text, and at most about a third larger for words."""
    fig = Figure(dpi=100)
    renderer = FigureCanvasAgg(fig).get_renderer()
    words = [*CLASSES, *(c.replace("_", " ") for c in CLASSES), "layout (threshold 0.48)", "argmax (max >= 0.05)"]
    words += ["living_room (Dining_1)", "room r12 (bedroom)", "0.96", "-12.5", "WWW MMM", "input\n(observed)"]
    for word, size, bold in itertools.product(words, (5, 8), (False, True)):
        box = fig.text(0, 0, word, fontsize=size, weight="bold" if bold else "normal").get_window_extent(renderer)
        w, h = text_size(word, size, bold)
        assert box.width <= w * 100 and box.height <= h * 100, word
        if word.isalpha():
            assert w * 100 <= 1.35 * box.width + 2, word


def test_label_boxes() -> None:
    bounds = (0.0, 0.0, 2.0, 1.0)
    taken = [(0.0, 0.0, 1.0, 1.0)]
    assert first_free([(0.5, 0.2, 1.5, 0.4), (1.0, 0.2, 1.8, 0.4)], taken, bounds) == (1.0, 0.2, 1.8, 0.4)
    assert first_free([(1.5, 0.2, 2.5, 0.4)], taken, bounds) is None  # leaves the bounds
    assert move_inside((1.5, -0.2, 2.5, 0.1), bounds) == (1.0, 0.0, 2.0, 0.30000000000000004)
    assert move_inside((0.2, 0.2, 0.4, 0.4), bounds) == (0.2, 0.2, 0.4, 0.4)
    marker = (0.9, 0.9, 1.1, 1.1)
    candidates = beside(1.0, 1.0, 0.5, 0.15, 0.1, 0.02)
    assert len(candidates) == 16 and not any(overlaps(c, marker) for c in candidates)
    assert candidates[0] == pytest.approx((1.12, 0.925, 1.62, 1.075))  # right of it, first


def test_panels_are_to_scale_until_too_thin() -> None:
    assert layout.panel_size(4.0, 2.0) == (layout.PANEL_IN, layout.PANEL_IN / 2)
    assert layout.panel_size(2.0, 4.0) == (layout.PANEL_IN / 2, layout.PANEL_IN)
    assert layout.panel_size(20.0, 1.0) == (layout.PANEL_IN, layout.MIN_PANEL_IN)  # a corridor, stretched


def test_search_plan_figure_is_readable() -> None:
    """Two levels, rooms numbered and named: no two texts overlap, one colour bar serves both panels."""
    from beliefscene.figures.plan import plan_figure
    from beliefscene.navigation.search import plan_search

    scene, _ = _crowded_scene()
    upstairs = tuple(
        Room(f"up{i}", Bounds((3.5 * i, 0.0, 3.0), (3.5 * i + 3.5, 3.0, 5.5)), type="bedroom", level=1)
        for i in range(3)
    )
    building = SceneGraph(
        "two levels", scene.rooms + upstairs, edges=(*scene.edges, ("h", "up0"), ("up0", "up1"), ("up1", "up2"))
    )
    with pytest.warns(BeliefSceneWarning, match="doors guessed"):
        result = plan_search(building, "towel", start=building.rooms[0].id)
    fig = plan_figure(building, result)
    assert _overlapping(fig) == []
    panels = [ax for ax in fig.axes if ax.get_title().startswith("level")]
    assert [ax.get_title() for ax in panels] == ["level 0", "level 1"]
    assert len(fig.axes) == 3  # the two panels and the one colour bar
    numbers = {t.get_text() for ax in panels for t in ax.texts if t.get_text().isdigit()}
    assert "1" in numbers
