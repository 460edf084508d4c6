"""Issue 21: no blind node is placed inside an observed object's footprint, except a table-top object on a
support (at its top); a room with no free cell leaves its blind nodes unplaced. Hand-made rooms on an
8 x 8 grid of a 4 m room (0.5 m cells), and the real validation buildings (skipped without them)."""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from beliefscene.composition.compose import (
    FOOTPRINT_TOLERANCE_M,
    blocking,
    centre_footprints,
    compose_scene,
    count_placed,
    place_blind_nodes,
)
from beliefscene.core.classes import TABLETOP_HALF_HEIGHT_M
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.labels import CLASS_INDEX, CLASSES
from beliefscene.core.scene import BlindNode, Bounds, ObjectNode, Room, SceneGraph
from beliefscene.io.scene_json import load_scene, save_scene
from beliefscene.navigation.evaluation import _footprint_distance

S = 8


def _room(blind: tuple[BlindNode, ...], objects: tuple[ObjectNode, ...] = (), size: float = 4.0) -> Room:
    return Room(id="r0", bounds=Bounds((0.0, 0.0, 0.0), (size, size, 2.5)), objects=objects, blind=blind)


def _size(values: np.ndarray) -> tuple[float, float, float]:
    return float(values[0]), float(values[1]), float(values[2])


def _maps(**cells: list[tuple[int, int, float]]) -> np.ndarray:
    maps = np.zeros((len(CLASSES), S, S), np.float32)
    for name, values in cells.items():
        for r, c, v in values:
            maps[CLASS_INDEX[name], r, c] = v
    return maps


def _inside(node: BlindNode, obj: ObjectNode) -> bool:
    assert node.position is not None
    return _footprint_distance(node.position, obj) == 0.0


def test_centre_footprints_are_the_cells_whose_centre_is_in_the_footprint() -> None:
    """The cells are those whose centre the evaluation's footprint distance puts inside, rotated or not."""
    objects = (ObjectNode("o1", "sofa", (1.3, 2.1, 0.4), (2.0, 0.9, 0.8), yaw=0.7),
               ObjectNode("o2", "table", (2.75, 1.25, 0.38), (1.0, 1.0, 0.76)),  # edges on cell centres
               ObjectNode("o3", "lamp", (3.2, 3.2, 0.8)))  # fmt: skip
    room = _room((), objects)
    covers = centre_footprints(room, S)
    xs, ys = cell_centres(room.bounds, S)
    for k, obj in enumerate(objects):
        expected = [[obj.size is not None and _footprint_distance((x, y, 0.0), obj) <= FOOTPRINT_TOLERANCE_M
                     for x in xs] for y in ys]  # fmt: skip
        assert covers[k].tolist() == expected
    assert covers[0].sum() > 4 and covers[1].sum() == 9 and not covers[2].any()  # the lamp has no size


def test_a_node_whose_best_cell_is_inside_the_sofa_is_placed_outside_it() -> None:
    """Every cell of real probability lies in the sofa, none beside it within 1 m holds a tenth of it: the node
    still goes to a cell outside the sofa's footprint (beside it, the nearest), not into it."""
    sofa = ObjectNode("o1", "sofa", (2.0, 2.0, 0.4), (2.6, 1.6, 0.8))  # cells (2..5, 1..6)
    room = _room((BlindNode("plant"), BlindNode("lamp")), (sofa,))
    inner = [(r, c, 0.9) for r in range(2, 6) for c in range(1, 7)]
    maps = _maps(plant=[*inner, (7, 7, 0.01)], lamp=inner)
    plant, lamp = place_blind_nodes(room, maps, S).blind
    assert plant.position is not None and lamp.position is not None
    assert not _inside(plant, sofa) and not _inside(lamp, sofa)
    assert plant.cell == (1, 3)  # 1 m from the best cell, (3, 3), beside the sofa; not (7, 7), of 0.01
    assert lamp.position[2] == pytest.approx(0.8)  # on the floor (its usual height), not lifted onto the sofa


def test_a_book_whose_best_cell_is_on_a_table_is_placed_on_top() -> None:
    table = ObjectNode("o1", "table", (1.25, 1.25, 0.38), (0.9, 0.9, 0.76))  # top at 0.76 m
    sofa = ObjectNode("o2", "sofa", (3.25, 3.25, 0.4), (0.9, 0.9, 0.8))
    room = _room((BlindNode("book"), BlindNode("chair")), (table, sofa))
    maps = _maps(book=[(2, 2, 0.9), (6, 6, 0.95)], chair=[(2, 2, 0.9), (6, 6, 0.95)])
    book, chair = place_blind_nodes(room, maps, S).blind
    assert book.cell == (2, 2) and _inside(book, table)  # the sofa's better cell is refused
    assert book.position is not None and book.position[2] == pytest.approx(0.76 + TABLETOP_HALF_HEIGHT_M["book"])
    assert chair.position is not None and not _inside(chair, sofa)  # a chair goes under a table, not in a sofa


def test_the_top_is_clipped_to_the_room_height() -> None:
    counter = ObjectNode("o1", "counter", (1.25, 1.25, 0.6), (0.9, 0.9, 1.2))  # top 1.2 m in a 1.3 m room
    room = Room("r0", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 1.3)), objects=(counter,), blind=(BlindNode("lamp"),))
    lamp = place_blind_nodes(room, _maps(lamp=[(2, 2, 0.9)]), S).blind[0]
    assert lamp.cell == (2, 2) and lamp.position is not None and lamp.position[2] == pytest.approx(1.3)


def test_a_lamp_is_not_placed_in_a_tall_wardrobe_nor_next_to_a_table_at_its_top() -> None:
    shelf = ObjectNode("o1", "shelf", (1.25, 1.25, 1.1), (0.9, 0.9, 2.2))  # too tall to stand on
    table = ObjectNode("o2", "table", (2.9, 2.9, 0.38), (0.4, 0.4, 0.76))  # overlaps cell (6, 6), not its centre
    room = _room((BlindNode("lamp"), BlindNode("vase")), (shelf, table))
    lamp, vase = place_blind_nodes(room, _maps(lamp=[(2, 2, 0.9)], vase=[(6, 6, 0.9)]), S).blind
    assert lamp.position is not None and not _inside(lamp, shelf) and lamp.position[2] < 1.5
    assert vase.cell == (6, 6) and vase.position is not None and not _inside(vase, table)
    assert vase.position[2] == pytest.approx(0.9)  # beside the table: its usual height, not the table's top


def test_a_room_full_of_furniture_leaves_its_nodes_unplaced(tmp_path: Path) -> None:
    """No cell outside the bed and the sofa: the plant and the lamp stay unplaced, with their count and
    probability, while the next room places its lamp on the table; counts and the JSON take them."""
    bed = ObjectNode("o1", "bed", (1.0, 1.5, 0.3), (2.2, 3.2, 0.6))
    sofa = ObjectNode("o2", "sofa", (2.5, 1.5, 0.4), (1.2, 3.2, 0.8))
    full = _room((BlindNode("plant", 2, probability=0.6), BlindNode("lamp")), (bed, sofa), 3.0)
    table = ObjectNode("o3", "table", (4.0, 1.0, 0.38), (0.9, 0.9, 0.76))
    free = Room(
        "r1", Bounds((3.0, 0.0, 0.0), (6.0, 3.0, 2.5)), objects=(table,), blind=(BlindNode("lamp", probability=0.3),)
    )
    assert centre_footprints(full, S)[blocking(full, "plant")].any(axis=0).all()
    maps = np.zeros((2, len(CLASSES), S, S), np.float32)
    maps[:, CLASS_INDEX["lamp"], 2, 2] = 0.9
    maps[0, :, 3:5, 3:5] = 1.0  # the full room's maps peak at its middle, in the furniture
    out = compose_scene(SceneGraph("full", (full, free)), maps)
    assert out.rooms[0].blind == full.blind  # unplaced, as given
    lamp = out.rooms[1].blind[0]
    assert lamp.probability == 0.3 and lamp.cell == (2, 2) and _inside(lamp, out.rooms[1].objects[0])
    assert lamp.position is not None and lamp.position[2] == pytest.approx(0.76 + TABLETOP_HALF_HEIGHT_M["lamp"])
    assert count_placed(out) == (1, 3)
    save_scene(out, tmp_path / "full.json")
    again = load_scene(tmp_path / "full.json").rooms
    assert [b.position is None for b in again[0].blind] == [True, True] and again[1].blind[0].position is not None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_node_of_random_rooms_is_inside_a_blocking_object(seed: int) -> None:
    """Random rooms of rotated furniture, random maps, several instances: every placed node is outside
    every object ``blocking`` names for its class, and a table-top node inside a support is at its top."""
    rng = np.random.default_rng(seed)
    labels = ["sofa", "bed", "table", "counter", "shelf", "chair", "curtain", "door", "lamp", "cushion"]
    blind_labels = ["lamp", "book", "chair", "plant", "cushion", "tv", "other", "sofa"]
    rooms = []
    for i in range(8):
        objects = tuple(
            ObjectNode(f"o{i}_{j}", str(rng.choice(labels)), (float(rng.uniform(0, 4)), float(rng.uniform(0, 4)),
                       float(rng.uniform(0.2, 1.2))), _size(rng.uniform(0.3, 2.0, 3)),
                       yaw=float(rng.uniform(-math.pi, math.pi)))
            for j in range(int(rng.integers(2, 9)))
        )  # fmt: skip
        blind = tuple(BlindNode(str(rng.choice(blind_labels)), int(rng.integers(1, 4))) for _ in range(3))
        rooms.append(Room(f"r{i}", Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)), objects=objects, blind=blind))
    scene = SceneGraph("random", tuple(rooms))
    out = compose_scene(scene, rng.random((len(rooms), len(CLASSES), 16, 16)).astype(np.float32) ** 4)
    placed = 0
    for room in out.rooms:
        for node in room.blind:
            if node.position is None:
                continue
            placed += 1
            label = None if node.label == "other" else node.label
            for obj, blocks in zip(room.objects, blocking(room, label), strict=True):
                assert not (blocks and _inside(node, obj)), (node, obj)
    assert placed > 20


# --- real data (skipped without ../shared/data) ---


def test_no_node_inside_another_object_on_the_validation_buildings(shared_data: Path) -> None:
    """``scripts/placement_real.py``'s counts, one seed: 0 placed nodes inside the footprint of any observed
    object of a class (its own and supports included) but table-top nodes on a support, at its top."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from placement_real import _inside_any, _on_top, hidden_scene

    from beliefscene.composition.compose import _supports
    from beliefscene.lab.real import load_building, validation_buildings
    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.complete import complete_scene

    buildings = validation_buildings(shared_data)
    if not all(path.is_file() for path in buildings.values()):
        pytest.skip("the validation buildings are not in ../shared/data")
    predictor = load_run(None)
    placed, on_top = 0, 0
    for name, path in buildings.items():
        seen, _ = hidden_scene(load_building(path), np.random.default_rng([0, len(name)]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            completion = complete_scene(seen, predictor, propose="never", open_vocabulary=False)
        for room in completion.completed.rooms:
            for node in room.blind:
                assert node.position is not None  # every validation room has free cells
                placed += 1
                top = _on_top(node.position, node.label, room)
                assert top or not _inside_any(node.position, room), (name, room.id, node)
                if node.label in TABLETOP_HALF_HEIGHT_M and any(
                    support and _inside(node, obj) for obj, support in zip(room.objects, _supports(room), strict=True)
                ):
                    assert _on_top(node.position, node.label, room), (name, room.id, node)
                    on_top += 1
    assert placed > 50 and on_top >= 1


def test_a_chair_is_neither_under_the_table_nor_inside_a_seen_chair() -> None:
    """Only a table-top class may stand inside an object (on a low support): a blind chair whose map peaks
    under the table and in the chair seen beside it goes to the nearest free cell."""
    table = ObjectNode("o1", "dining_table", (2.0, 2.0, 0.38), (1.4, 1.4, 0.76))
    chair = ObjectNode("o2", "chair", (3.25, 2.0, 0.45), (0.5, 0.5, 0.9))
    room = _room((BlindNode("chair"),), (table, chair))
    maps = _maps(chair=[(r, c, 0.9) for r in range(2, 6) for c in range(2, 8)])
    (node,) = place_blind_nodes(room, maps, S).blind
    assert node.position is not None and not _inside(node, table) and not _inside(node, chair)
    assert blocking(room, "chair").tolist() == [True, True]
    assert blocking(room, "book").tolist() == [False, True]  # a book may lie on the table, not on the chair


def test_no_node_of_the_example_is_inside_an_object_but_on_top() -> None:
    """``resources/field_test.json`` completed as ``predict`` does it (proposals on): every placed node is
    outside every observed object of a class, or a table-top node on a support at its top."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from placement_real import _inside_any, _on_top

    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.complete import complete_scene

    scene = load_scene(Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "field_test.json")
    completion = complete_scene(scene, load_run(None))
    nodes = [(node, room) for room in completion.completed.rooms for node in room.blind if node.position is not None]
    assert len(nodes) >= 3
    for node, room in nodes:
        assert node.position is not None
        assert _on_top(node.position, node.label, room) or not _inside_any(node.position, room), (room.id, node)
