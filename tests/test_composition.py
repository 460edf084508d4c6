"""Layout, blind-node placement and proposals on tiny hand-made rooms and maps."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from beliefscene.composition.calibration import calibrate
from beliefscene.composition.compose import compose_scene, expected_distance, place_blind_nodes
from beliefscene.composition.presence import REPEATS, another_probability, room_type_posterior, unseen_presence
from beliefscene.composition.proposals import PROPOSAL_PROBABILITY, propose_blind_nodes
from beliefscene.composition.room_layout import EMPTY, layout, resolve_threshold
from beliefscene.composition.support import judge
from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.heatmaps import cell_centres, expected_occupancy, room_footprints
from beliefscene.core.labels import CLASS_INDEX, CLASSES
from beliefscene.core.scene import BlindNode, Bounds, ObjectNode, Room, SceneGraph

C = len(CLASSES)
S = 8


def _room(blind: tuple[BlindNode, ...], objects: tuple[ObjectNode, ...] = (), **kw: Any) -> Room:
    bounds = kw.pop("bounds", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)))
    return Room(id="r0", bounds=bounds, objects=objects, blind=blind, **kw)


def _maps(**cells: list[tuple[int, int, float]]) -> np.ndarray:
    maps = np.zeros((C, S, S), np.float32)
    for name, values in cells.items():
        for r, c, v in values:
            maps[CLASS_INDEX[name], r, c] = v
    return maps


def _placed(room: Room) -> list[BlindNode]:
    return [b for b in room.blind if b.position is not None]


# ------------------------------------------------------------------------------------------- layout


def test_layout_argmax_and_threshold() -> None:
    maps = _maps(table=[(0, 0, 0.9), (1, 1, 0.2)], chair=[(0, 0, 0.5), (1, 1, 0.3), (2, 2, 0.04)])
    out = layout(maps, threshold=0.25)
    assert out.shape == (S, S) and out.dtype == np.int64
    assert out[0, 0] == CLASS_INDEX["table"]
    assert out[1, 1] == CLASS_INDEX["chair"]
    assert out[2, 2] == EMPTY and (out == EMPTY).sum() == S * S - 2


def test_default_threshold_is_relative_to_the_peak() -> None:
    maps = _maps(table=[(0, 0, 0.4), (1, 1, 0.15), (2, 2, 0.25)])
    assert resolve_threshold(maps) == pytest.approx(0.2)
    out = layout(maps)
    assert out[0, 0] == out[2, 2] == CLASS_INDEX["table"] and out[1, 1] == EMPTY
    assert (layout(np.zeros((C, S, S))) == EMPTY).all()  # below the absolute floor
    assert resolve_threshold(maps, 0.7) == 0.7


# ---------------------------------------------------------------------------------------- placement


def test_one_instance_per_cell_with_cell_and_position() -> None:
    room = _room((BlindNode("lamp"), BlindNode("plant", probability=0.7)))
    maps = _maps(lamp=[(3, 3, 0.9)], plant=[(3, 3, 0.8), (5, 1, 0.3)])
    out = place_blind_nodes(room, maps, S)
    lamp, plant = out.blind
    # the lamp took (3, 3) first; the plant stands beside it, where its map's weight is, not at (5, 1)
    assert lamp.cell == (3, 3) and plant.cell is not None and plant.cell != (3, 3)
    assert max(abs(plant.cell[0] - 3), abs(plant.cell[1] - 3)) == 1
    assert plant.probability == 0.7 and lamp.count == plant.count == 1
    xs, ys = cell_centres(room.bounds, S)
    assert lamp.position is not None and lamp.position[:2] == pytest.approx((xs[3], ys[3]))


def test_several_instances_spread_on_distinct_cells() -> None:
    room = _room((BlindNode("chair", count=3),))
    # a blob around (4, 4): neighbours score almost as high as the peak
    maps = np.zeros((C, S, S), np.float32)
    rr, cc = np.mgrid[0:S, 0:S]
    maps[CLASS_INDEX["chair"]] = np.exp(-((rr - 4) ** 2 + (cc - 4) ** 2) / 6.0)
    out = place_blind_nodes(room, maps, S)
    cells = [b.cell for b in out.blind]
    assert len(cells) == 3 and len(set(cells)) == 3 and (4, 4) in cells
    pos = np.array([b.position[:2] for b in out.blind if b.position is not None])
    dists = [np.hypot(*(pos[i] - pos[j])) for i in range(3) for j in range(i + 1, 3)]
    assert min(dists) >= 0.6 - 1e-9  # min distance between instances of a class


def test_a_chair_whose_map_peaks_on_a_table_stands_beside_it() -> None:
    table = ObjectNode("o1", "table", (1.25, 1.25, 0.38), (0.4, 0.4, 0.76))  # cell (2, 2) of an 8-grid
    room = _room((BlindNode("chair"),), (table,))
    maps = _maps(chair=[(2, 2, 0.80), (6, 6, 0.75)])
    (chair,) = place_blind_nodes(room, maps, S).blind
    assert chair.position is not None and judge(room, chair)[1]["free"]  # not inside the table
    assert np.hypot(chair.position[0] - 1.25, chair.position[1] - 1.25) < 0.8  # beside it, not at (6, 6)


def test_a_table_top_class_goes_on_the_table_not_into_the_sofa() -> None:
    """Issue 21: a predicted lamp inside the sofa's footprint. For a table-top class a support's footprint
    is free (it stands there) and any other object's is occupied."""
    sofa = ObjectNode("o1", "sofa", (1.25, 1.25, 0.4), (0.4, 0.4, 0.8))  # cell (2, 2)
    table = ObjectNode("o2", "table", (3.25, 3.25, 0.38), (0.4, 0.4, 0.76))  # cell (6, 6)
    room = _room((BlindNode("lamp"),), (sofa, table))
    lamp = place_blind_nodes(room, _maps(lamp=[(2, 2, 0.30), (6, 6, 0.80)]), S).blind[0]
    assert lamp.cell == (6, 6) and lamp.position is not None
    assert lamp.position[2] == pytest.approx(0.76 + 0.25)  # on the table top
    lamp = place_blind_nodes(room, _maps(lamp=[(2, 2, 0.80), (6, 6, 0.30)]), S).blind[0]
    rule, checks = judge(room, lamp)
    assert rule == "floor" and all(checks.values())  # a floor lamp beside the sofa, not in it


def test_a_tall_shelf_lifts_nothing() -> None:
    """Issue 21: a lamp at z = 2.67 m on top of a 2.28 m shelf. A support higher than 1.5 m carries nothing on
    its top: the lamp goes to free floor beside it, a vase stands on a board in it, at a vase's usual height."""
    shelf = ObjectNode("o1", "shelf", (1.25, 1.25, 1.14), (0.4, 0.4, 2.28))
    room = _room((BlindNode("lamp"), BlindNode("vase")), (shelf,))
    out = place_blind_nodes(room, _maps(lamp=[(2, 2, 0.80), (6, 6, 0.75)], vase=[(2, 2, 0.9)]), S)
    lamp, vase = out.blind
    rule, checks = judge(room, lamp, out.blind)
    assert rule == "floor" and all(checks.values())  # on the floor beside the shelf, not on its top
    assert vase.cell == (2, 2) and vase.position is not None and vase.position[2] == pytest.approx(0.9)


def test_occupied_cell_used_when_far_better() -> None:
    table = ObjectNode("o1", "table", (1.25, 1.25, 0.38), (0.4, 0.4, 0.76))
    room = _room((BlindNode("lamp"),), (table,))
    maps = _maps(lamp=[(2, 2, 0.80), (6, 6, 0.50)])
    lamp = place_blind_nodes(room, maps, S).blind[0]
    assert lamp.cell == (2, 2)
    assert lamp.position is not None and lamp.position[2] == pytest.approx(0.76 + 0.25)  # on the table top


def test_placed_where_the_map_weighs_most_not_at_an_isolated_peak() -> None:
    # one cell at 0.5 in a corner, five around (6, 6) at 0.45: the expected distance is least at (6, 6)
    room = _room((BlindNode("plant"),))
    maps = _maps(plant=[(1, 1, 0.50), (6, 6, 0.45), (5, 6, 0.45), (7, 6, 0.45), (6, 5, 0.45), (6, 7, 0.45)])
    assert place_blind_nodes(room, maps, S).blind[0].cell == (6, 6)


def test_expected_distance() -> None:
    xs, ys = cell_centres(Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)), S)
    centres = np.meshgrid(xs, ys)
    inside = np.ones((S, S), bool)
    one = _maps(plant=[(2, 5, 0.3)])[CLASS_INDEX["plant"]]
    point = np.array([[0.0, 0.0]])
    assert expected_distance(point, one, inside, centres)[0] == pytest.approx(np.hypot(xs[5], ys[2]))
    two = _maps(plant=[(0, 0, 0.4), (7, 7, 0.2)])[CLASS_INDEX["plant"]]
    d = [np.hypot(xs[0], ys[0]), np.hypot(xs[7], ys[7])]
    for sharpness, w in ((1.0, 0.2 / 0.6), (2.0, 0.04 / 0.2)):  # weights are the map to the power
        got = expected_distance(point, two, inside, centres, sharpness)[0]
        assert got == pytest.approx((1 - w) * d[0] + w * d[1])
    assert expected_distance(point, np.zeros((S, S)), inside, centres)[0] == pytest.approx(
        np.mean(np.hypot(*centres))
    )  # a zero map: every inside cell alike


def test_unknown_label_warns_and_stays_unplaced() -> None:
    room = _room((BlindNode("flux capacitor"), BlindNode("potted plant")))
    maps = _maps(plant=[(1, 2, 0.5)])
    with pytest.warns(BeliefSceneWarning, match="flux capacitor"):
        out = place_blind_nodes(room, maps, S)
    assert out.blind[0] == room.blind[0]
    assert out.blind[1].cell == (1, 2) and out.blind[1].label == "potted plant"


def test_input_not_mutated() -> None:
    room = _room((BlindNode("chair", count=2),))
    maps = _maps(chair=[(1, 1, 0.5)])
    before, maps_before = repr(room), maps.copy()
    out = place_blind_nodes(room, maps, S)
    assert repr(room) == before and np.array_equal(maps, maps_before)
    assert out is not room and len(out.blind) == 2 and len(room.blind) == 1


def test_grid_mismatch_raises() -> None:
    with pytest.raises(ValueError, match="grid"):
        place_blind_nodes(_room((BlindNode("lamp"),)), np.zeros((C, S, S)), 16)


def _inside(room: Room, node: BlindNode) -> bool:
    assert node.position is not None
    (x0, y0, z0), (x1, y1, z1) = room.bounds.min, room.bounds.max
    x, y, z = node.position
    return x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1


@pytest.mark.parametrize("seed", range(5))
def test_every_placed_node_inside_a_non_square_room(seed: int) -> None:
    rng = np.random.default_rng(seed)
    bounds = Bounds((-3.2, 5.1, 0.1), (4.7, 6.9, 1.3))  # 7.9 m x 1.8 m, low ceiling
    blind = tuple(BlindNode(name, count=int(rng.integers(1, 5))) for name in ("chair", "lamp", "clock", "table"))
    objects = (ObjectNode("o1", "table", (0.0, 6.0, 0.4), (1.0, 0.8, 0.8)),)
    room = _room(blind, objects, bounds=bounds)
    # hypothesis-like random maps: sparse noise, some all-zero classes, ties
    maps = rng.random((C, 16, 16)).astype(np.float32) * (rng.random((C, 1, 1)) > 0.3)
    maps[CLASS_INDEX["table"]] = 0.0
    out = place_blind_nodes(room, maps, 16)
    placed = _placed(out)
    assert len(placed) == sum(b.count for b in blind)
    assert all(_inside(room, b) for b in placed)
    assert len({b.cell for b in placed}) == len(placed)


def test_placement_respects_the_floor_polygon() -> None:
    # an L-shaped room: the top-right quarter of the box is outside
    polygon = ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 4.0), (0.0, 4.0))
    room = _room((BlindNode("plant", count=2),), polygon=polygon)
    maps = np.zeros((C, S, S), np.float32)
    maps[CLASS_INDEX["plant"], 4:, 4:] = 1.0  # the model likes the missing quarter
    maps[CLASS_INDEX["plant"], 0, 0] = 0.2
    out = place_blind_nodes(room, maps, S)
    for node in out.blind:
        assert node.cell is not None and not (node.cell[0] >= 4 and node.cell[1] >= 4)


def test_compose_scene_per_room_with_observed_maps() -> None:
    sofa = ObjectNode("o1", "sofa", (1.0, 1.0, 0.4), (1.8, 0.8, 0.8))
    rooms = (
        _room((BlindNode("sofa"),), (sofa,)),
        Room("r1", Bounds((4.0, 0.0, 0.0), (9.0, 3.0, 2.5)), blind=(BlindNode("lamp", count=2),)),
    )
    scene = SceneGraph("b", rooms, edges=(("r0", "r1"),))
    maps = np.zeros((2, C, S, S), np.float32)
    cls, masks = room_footprints(rooms[0], S)
    blurred = expected_occupancy(cls, masks, C)
    maps[0] = 0.5 * blurred + 0.5 * np.roll(blurred, 3, axis=2)
    maps[1, CLASS_INDEX["lamp"], 2, 2:5] = [0.3, 0.6, 0.5]
    out = compose_scene(scene, maps)
    assert [r.id for r in out.rooms] == ["r0", "r1"] and out.edges == scene.edges
    assert all(_inside(room, b) for room in out.rooms for b in room.blind)
    assert out.rooms[0].blind[0].cell is not None
    assert {b.cell for b in out.rooms[1].blind} == {(2, 3), (2, 4)}
    with pytest.raises(ValueError):
        compose_scene(scene, maps[:1])


# ---------------------------------------------------------------------------------------- proposals


@dataclass(frozen=True)
class _Ontology:
    rooms: tuple[str, ...]
    classes: tuple[str, ...]
    matrix: np.ndarray


ONTOLOGY = _Ontology(
    rooms=("bathroom", "kitchen", "bedroom"),
    classes=("toilet", "sink", "towel", "mirror", "bathtub", "stove", "refrigerator", "bed", "lamp", "door"),
    matrix=np.array(
        [
            [0.95, 0.95, 0.9, 0.8, 0.6, 0.0, 0.0, 0.0, 0.1, 0.95],
            [0.0, 0.9, 0.3, 0.0, 0.0, 0.95, 0.95, 0.0, 0.1, 0.9],
            [0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.95, 0.8, 0.95],
        ]
    ),
)


def test_bathroom_like_room_gets_toilet_and_sink() -> None:
    objects = (
        ObjectNode("o1", "towel", (0.5, 0.5, 1.0)),
        ObjectNode("o2", "bathtub", (2.0, 1.0, 0.3), (1.6, 0.7, 0.6)),
        ObjectNode("o3", "mirror", (3.0, 3.9, 1.5)),
    )
    room = _room((), objects)
    post = room_type_posterior(["towel", "bathtub", "mirror"], ONTOLOGY)
    assert post.argmax() == 0 and post.sum() == pytest.approx(1.0)
    scene = SceneGraph("b", (room,))
    out = propose_blind_nodes(scene, ONTOLOGY)
    labels = {b.label for b in out.rooms[0].blind}
    assert {"toilet", "sink"} <= labels
    assert "door" not in labels and not labels & {"bathtub", "mirror", "stove", "bed"}
    by_label = {b.label: b for b in out.rooms[0].blind}  # a seen towel comes back only as one more of a set
    # the type is inferred here: each states the calibrated value of the untyped map
    towel = float(calibrate(np.array([another_probability(REPEATS["towel"])]))[0])
    assert "towel" not in by_label or by_label["towel"].probability == pytest.approx(towel)
    stated = unseen_presence(room, ONTOLOGY)
    for b in by_label.values():
        assert b.probability is not None and 0 < b.probability <= 1
        assert b.probability == pytest.approx(float(stated[CLASSES.index(b.label)]))
    assert scene.rooms[0].blind == ()  # input unchanged


def test_room_type_metadata_and_companion_counts() -> None:
    chair = ObjectNode("o2", "chair", (1.0, 1.5, 0.45))
    objects = (ObjectNode("o1", "dining_table", (1.0, 1.0, 0.38), (1.2, 0.8, 0.76)), chair)
    room = _room((), objects, type="kitchen")
    blind = propose_blind_nodes(SceneGraph("b", (room,)), ONTOLOGY).rooms[0].blind
    by_label = {b.label: b for b in blind}
    assert {"stove", "refrigerator", "sink"} <= set(by_label)
    assert by_label["chair"].count == 3  # 4 chairs per dining table, one seen
    assert "toilet" not in by_label


def test_objects_that_come_in_sets_are_proposed_once_more() -> None:
    objects = (ObjectNode("o1", "chair", (1.0, 1.5, 0.45)), ObjectNode("o2", "mirror", (3.0, 1.0, 1.5)))
    room = _room((), objects)
    by_label = {b.label: b for b in propose_blind_nodes(SceneGraph("b", (room,)), ONTOLOGY).rooms[0].blind}
    chair, mirror = another_probability(REPEATS["chair"]), another_probability(REPEATS["mirror"])
    assert chair >= PROPOSAL_PROBABILITY > mirror
    assert by_label["chair"].count == 1  # the type is inferred: the stated probability is the calibrated one
    assert by_label["chair"].probability == pytest.approx(float(calibrate(np.array([chair]))[0]))
    assert "mirror" not in by_label  # a second mirror is rare
    already = _room((BlindNode("chair"),), objects)  # the chair the robot was told about counts as the second
    blind = propose_blind_nodes(SceneGraph("b", (already,)), ONTOLOGY).rooms[0].blind
    assert [b.label for b in blind].count("chair") == 1


# ------------------------------------------------------------------------------------------ figures


def _small_completed() -> tuple[SceneGraph, np.ndarray]:
    sofa = ObjectNode("o1", "sofa", (1.0, 1.0, 0.4), (1.8, 0.8, 0.8))
    rooms = (_room((BlindNode("lamp"),), (sofa,)), Room("r1", Bounds((4.0, 0.0, 0.0), (9.0, 3.0, 2.5))))
    scene = SceneGraph("b", rooms, edges=(("r0", "r1"),))
    maps = np.zeros((2, C, S, S), np.float32)
    maps[0, CLASS_INDEX["lamp"], 1:4, 1:4] = 0.4
    maps[0, CLASS_INDEX["sofa"], 0:3, 0:4] = 0.8
    return compose_scene(scene, maps), maps


def test_scene3d_html_is_self_contained(tmp_path: Path) -> None:
    from beliefscene.figures.scene3d import most_related_class, plot_scene3d

    scene, maps = _small_completed()
    assert most_related_class(scene.rooms[0], maps[0], CLASS_INDEX["lamp"], CLASSES) == CLASS_INDEX["sofa"]
    html = plot_scene3d(scene, maps, tmp_path / "bsg.html").read_text()
    assert '<script src="http' not in html and "cdn.plot.ly" not in html.split("<body>")[-1][:2000]
    assert "Plotly.newPlot" in html and len(html) > 1_000_000  # plotly.js itself is inside
    assert "r0: SoI lamp heatmap" in html and "blind nodes" in html


def test_room_composition_png_with_truth(tmp_path: Path) -> None:
    from beliefscene.figures.layout import plot_room_composition

    scene, maps = _small_completed()
    path = plot_room_composition(scene.rooms[0], maps[0], tmp_path / "r0.png", truth=maps[0] * 0.9)
    assert path.read_bytes()[:4] == b"\x89PNG"
