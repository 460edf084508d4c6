"""Issue 33: every placed blind node stands where such an object can stand (``composition.support``): wall
objects on the wall line at their height, floor objects against a wall where their class stands so, on free
floor otherwise, table-top objects on a support's top; nothing overlaps an observed object, a doorway or
another blind node; a node with no admissible cell stays unplaced with a warning. Hand-made rooms on an 8 x 8
grid of a 4 m room (0.5 m cells), random rooms, and the real validation buildings (skipped without them)."""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from beliefscene.composition.compose import compose_scene, count_placed, place_blind_nodes
from beliefscene.composition.support import Boxes, judge, node_box, overlaps, rules, wall_distance
from beliefscene.core.classes import FACTS
from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.labels import CLASS_INDEX, CLASSES
from beliefscene.core.scene import BlindNode, Bounds, ObjectNode, Room, SceneGraph
from beliefscene.io.scene_json import load_scene, save_scene

S = 8


def _room(blind: tuple[BlindNode, ...], objects: tuple[ObjectNode, ...] = (), size: float = 4.0) -> Room:
    return Room(id="r0", bounds=Bounds((0.0, 0.0, 0.0), (size, size, 2.5)), objects=objects, blind=blind)


def _box(sides: np.ndarray) -> tuple[float, float, float]:
    """A size (dx, dy, dz) in metres from three numbers."""
    return (float(sides[0]), float(sides[1]), float(sides[2]))


def _maps(**cells: list[tuple[int, int, float]]) -> np.ndarray:
    maps = np.full((len(CLASSES), S, S), 1e-3, np.float32)
    for name, values in cells.items():
        for r, c, v in values:
            maps[CLASS_INDEX[name], r, c] = v
    return maps


def _holds(room: Room) -> None:
    for node in room.blind:
        if node.position is not None:
            rule, checks = judge(room, node, room.blind)
            assert all(checks.values()), (node, rule, checks)


def test_every_class_has_a_rule_from_its_facts() -> None:
    assert rules("window") == ("wall",) and rules("picture") == ("wall",) and rules("clock") == ("support", "wall")
    assert rules("bed") == ("against_wall",) and rules("refrigerator") == ("against_wall",)
    assert rules("chair") == ("floor",) and rules("lamp") == ("support", "floor")
    assert rules("vase") == ("support", "unseen_support") and rules("tv") == ("support", "against_wall")
    assert all(rules(name) for name in FACTS)


def test_a_window_whose_map_peaks_inside_the_room_goes_on_the_wall_at_its_height() -> None:
    room = _room((BlindNode("window"),))
    (window,) = place_blind_nodes(room, _maps(window=[(1, 3, 0.9)]), S).blind  # 0.75 m from the wall y = 0
    assert window.position is not None and window.size is not None
    assert window.position[1] == pytest.approx(window.size[1] / 2, abs=0.03)  # its back on the wall
    assert window.position[2] == pytest.approx(FACTS["window"].height_m)
    assert math.cos(window.yaw) == pytest.approx(1.0)  # along the wall
    _holds(place_blind_nodes(room, _maps(window=[(1, 3, 0.9)]), S))


def test_a_refrigerator_stands_with_its_back_and_a_bed_with_its_head_on_a_wall() -> None:
    room = _room((BlindNode("refrigerator"), BlindNode("bed")))
    out = place_blind_nodes(room, _maps(refrigerator=[(3, 3, 0.9)], bed=[(4, 6, 0.9)]), S)
    fridge, bed = out.blind
    assert fridge.position is not None and bed.position is not None and bed.size is not None
    assert wall_distance(room, np.array([fridge.position[:2]]))[0][0] == pytest.approx(0.35 + 0.015, abs=0.02)
    assert fridge.position[2] == pytest.approx(0.9)  # on the floor: half its height
    # the bed's length points into the room from the wall x = 4 (its head there)
    assert bed.position[0] == pytest.approx(4.0 - bed.size[0] / 2, abs=0.03)
    assert abs(math.cos(bed.yaw)) == pytest.approx(1.0)
    assert judge(out, bed, out.blind) == ("against_wall", {k: True for k in judge(out, bed, out.blind)[1]})
    _holds(out)


def test_a_lamp_goes_on_the_table_and_no_node_into_the_sofa() -> None:
    table = ObjectNode("o1", "table", (1.25, 1.25, 0.38), (0.9, 0.9, 0.76))
    sofa = ObjectNode("o2", "sofa", (2.75, 2.75, 0.4), (2.0, 0.9, 0.8), yaw=0.4)
    room = _room((BlindNode("lamp"), BlindNode("plant"), BlindNode("chair", 2)), (table, sofa))
    maps = _maps(lamp=[(2, 2, 0.9)], plant=[(5, 5, 0.9)], chair=[(5, 5, 0.9), (5, 6, 0.8)])
    out = place_blind_nodes(room, maps, S)
    lamp = out.blind[0]
    assert lamp.position is not None and lamp.position[2] == pytest.approx(0.76 + 0.25)  # its bottom on the top
    assert judge(out, lamp)[0] == "support"
    sofa_box = Boxes.of([(sofa.position, (2.0, 0.9, 0.8), sofa.yaw)])
    for node in out.blind[1:]:
        assert node.position is not None and not overlaps(node_box(node), sofa_box).any()
    _holds(out)


def test_a_vase_with_no_seen_support_stands_at_a_support_height() -> None:
    (vase,) = place_blind_nodes(_room((BlindNode("vase"),)), _maps(vase=[(4, 4, 0.9)]), S).blind
    assert vase.position is not None and vase.position[2] == pytest.approx(FACTS["vase"].height_m)
    assert judge(_room((vase,)), vase)[0] == "unseen_support"


def test_nothing_stands_in_a_doorway() -> None:
    door = ObjectNode("d", "door", (2.0, 0.05, 1.05), (0.9, 0.1, 2.1))
    room = _room((BlindNode("chair"),), (door,))
    (chair,) = place_blind_nodes(room, _maps(chair=[(0, 3, 0.9), (0, 4, 0.9), (1, 3, 0.9), (1, 4, 0.9)]), S).blind
    assert chair.position is not None and chair.position[1] - 0.25 >= 0.1 + 0.6 - 0.03


def test_a_full_room_leaves_its_node_unplaced_with_one_warning(tmp_path: Path) -> None:
    bed = ObjectNode("o1", "bed", (1.5, 1.5, 0.3), (3.0, 3.0, 0.6))
    full = _room((BlindNode("sofa", 1, probability=0.6),), (bed,), 3.0)
    free = Room("r1", Bounds((3.0, 0.0, 0.0), (6.0, 3.0, 2.5)), blind=(BlindNode("lamp", probability=0.3),))
    maps = np.full((2, len(CLASSES), 16, 16), 0.1, np.float32)
    with pytest.warns(BeliefSceneWarning, match="no admissible cell") as caught:
        out = compose_scene(SceneGraph("full", (full, free)), maps)
    assert len([w for w in caught if "admissible" in str(w.message)]) == 1
    assert out.rooms[0].blind == full.blind and count_placed(out) == (1, 1)
    save_scene(out, tmp_path / "full.json")
    again = load_scene(tmp_path / "full.json").rooms[1].blind[0]
    assert again.size == out.rooms[1].blind[0].size and again.yaw == pytest.approx(out.rooms[1].blind[0].yaw)


def test_a_node_takes_the_size_of_the_rooms_objects_of_its_class() -> None:
    chair = ObjectNode("c", "chair", (0.5, 0.5, 0.4), (0.6, 0.6, 0.8))
    (node,) = place_blind_nodes(_room((BlindNode("chair"),), (chair,)), _maps(chair=[(6, 6, 0.9)]), S).blind
    assert node.size == pytest.approx((0.6, 0.6, 0.8)) and node.position is not None
    assert node.position[2] == pytest.approx(0.4)


def test_candidates_are_sorted_best_first() -> None:
    rng = np.random.default_rng(0)
    maps = rng.random((len(CLASSES), S, S)).astype(np.float32)
    (node,) = place_blind_nodes(_room((BlindNode("chair"),)), maps, S).blind
    probabilities = [c.probability for c in node.candidates]
    assert len(probabilities) > 1 and probabilities == sorted(probabilities, reverse=True)


@pytest.mark.parametrize("seed", [0, 1])
def test_every_node_of_random_rooms_holds_its_rule(seed: int) -> None:
    """Random rooms of rotated furniture and doors, polygons, random maps, several instances of every kind of
    rule: every placed node holds every check, and blind nodes of a room do not overlap each other."""
    rng = np.random.default_rng(seed)
    labels = ["sofa", "bed", "table", "counter", "shelf", "chair", "curtain", "door", "lamp", "cushion", "window"]
    blind_labels = ["lamp", "book", "chair", "plant", "picture", "tv", "window", "bed", "refrigerator", "vase"]
    rooms = []
    for i in range(6):
        objects = tuple(
            ObjectNode(f"o{i}_{j}", str(rng.choice(labels)), (float(rng.uniform(0, 5)), float(rng.uniform(0, 4)),
                       float(rng.uniform(0.2, 1.2))), _box(rng.uniform(0.3, 1.5, 3)),
                       yaw=float(rng.uniform(-math.pi, math.pi)))
            for j in range(int(rng.integers(1, 6)))
        )  # fmt: skip
        blind = tuple(BlindNode(str(rng.choice(blind_labels)), int(rng.integers(1, 3))) for _ in range(3))
        polygon = ((0.0, 0.0), (5.0, 0.0), (5.0, 2.0), (2.5, 4.0), (0.0, 4.0)) if i % 2 else None
        rooms.append(Room(f"r{i}", Bounds((0.0, 0.0, 0.0), (5.0, 4.0, 2.5)), objects=objects, blind=blind,
                          polygon=polygon))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = compose_scene(SceneGraph("random", tuple(rooms)), rng.random((6, len(CLASSES), 16, 16)) ** 4)
    placed = 0
    for room in out.rooms:
        _holds(room)
        placed += sum(node.position is not None for node in room.blind)
    assert placed > 15


# --- real data (skipped without ../shared/data) ---


def test_no_violation_on_the_validation_buildings(shared_data: Path) -> None:
    """``scripts/placement_real.py``'s judge, one seed, the four validation buildings: every placed node holds
    every check of its rule."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from placement_real import hidden_scene

    from beliefscene.lab.real import load_building, validation_buildings
    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.complete import complete_scene

    buildings = validation_buildings(shared_data)
    if not all(path.is_file() for path in buildings.values()):
        pytest.skip("the validation buildings are not in ../shared/data")
    predictor = load_run(None)
    placed = 0
    for name, path in buildings.items():
        seen, _ = hidden_scene(load_building(path), np.random.default_rng([0, len(name)]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            completion = complete_scene(seen, predictor, propose="never", open_vocabulary=False)
        for room in completion.completed.rooms:
            _holds(room)
            placed += sum(node.position is not None for node in room.blind)
    assert placed > 50


def test_every_node_of_the_example_holds_its_rule() -> None:
    """``resources/field_test.json`` completed as ``predict`` does it (proposals on)."""
    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.complete import complete_scene

    scene = load_scene(Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "field_test.json")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        completion = complete_scene(scene, load_run(None))
    assert count_placed(completion.completed)[0] >= 3
    for room in completion.completed.rooms:
        _holds(room)


def test_a_door_stands_in_the_wall_shared_with_its_neighbour_and_a_window_in_an_outer_wall() -> None:
    """Two 4 m rooms side by side (the wall x = 4 shared) joined by an edge: the door's map peaks at the
    outer wall x = 0, the window's at the shared wall; each goes to the wall its fact asks for (the window to
    the nearest outer wall). Without the edge each stays where its map peaks."""
    blind = (BlindNode("door"), BlindNode("window"))
    left = Room(id="a", bounds=Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)), blind=blind)
    right = Room(id="b", bounds=Bounds((4.0, 0.0, 0.0), (8.0, 4.0, 2.5)))
    maps = np.stack([_maps(door=[(4, 0, 0.9)], window=[(4, 7, 0.9)]), _maps()])
    joined = compose_scene(SceneGraph("two", (left, right), edges=(("a", "b"),)), maps).rooms[0]
    door, window = (node.position for node in joined.blind)
    assert door is not None and window is not None
    assert abs(door[0] - 4.0) < 0.1  # in the shared wall
    assert window[0] < 4.0 - 0.3 and min(window[1], 4.0 - window[1]) < 0.1  # on the wall y = 0 or y = 4
    _holds(joined)
    alone = compose_scene(SceneGraph("two", (left, right)), maps).rooms[0]
    door, window = (node.position for node in alone.blind)
    assert door is not None and window is not None and door[0] < 0.1 and window[0] > 3.9
