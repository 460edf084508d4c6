"""The hiding rule: the dataset's samples and scene-level blinding (the demo's example) hide alike."""

from __future__ import annotations

import numpy as np

from beliefscene.cli.demo import DEMO_SEED, example_building
from beliefscene.core.hiding import MAX_HIDDEN_FRACTION, blind, choose_hidden
from beliefscene.core.labels import map_label
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.data.dataset import encode_building
from beliefscene.procedural import building_seed, generate_building


def _room(room_id: str, labels: list[str], x0: float) -> Room:
    objects = tuple(
        ObjectNode(id=f"{room_id}o{k}", label=label, position=(x0 + 0.3 + 0.4 * k, 1.0, 0.4), size=(0.3, 0.3, 0.5))
        for k, label in enumerate(labels)
    )
    return Room(id=room_id, bounds=Bounds((x0, 0.0, 0.0), (x0 + 4.0, 3.0, 2.5)), objects=objects)


def _building() -> SceneGraph:
    """Rooms of 0, 1, 2 and 7 objects of a known class, some with objects of unknown labels between them."""
    rooms = (
        _room("empty", [], 0.0),
        _room("unknown", ["spaceship"], 4.0),
        _room("one", ["bed"], 8.0),
        _room("one-among-unknown", ["spaceship", "lamp", "spaceship"], 12.0),
        _room("two", ["sofa", "tv"], 16.0),
        _room("seven", ["chair", "spaceship", "chair", "table", "plant", "lamp", "book", "clock"], 20.0),
    )
    return SceneGraph(id="b", rooms=rooms, source="test")


def _dataset_indices(scene: SceneGraph, hidden: dict[str, tuple[ObjectNode, ...]]) -> list[int]:
    """The hidden objects as the dataset numbers them: the known-class objects of each room, in order."""
    indices, offset = [], 0
    for room in scene.rooms:
        known = [o for o in room.objects if map_label(o.label) is not None]
        gone = {o.id for o in hidden.get(room.id, ())}
        indices += [offset + k for k, o in enumerate(known) if o.id in gone]
        offset += len(known)
    return indices


def test_blind_hides_the_objects_a_dataset_sample_hides() -> None:
    scene = _building()
    single_hidden = set()
    for seed in range(200):
        sample = encode_building(scene, grid=4, samples=1, seed=seed).samples_hidden[0]
        bsg, hidden = blind(scene, np.random.default_rng(seed))
        assert _dataset_indices(scene, hidden) == sample.tolist()
        assert sum(b.count for room in bsg.rooms for b in room.blind) == len(sample)
        single_hidden.add("one" in hidden)
    assert single_hidden == {True, False}  # a one-object room hides its object half the time, in both


def test_the_demo_example_is_hidden_by_the_rule_of_the_training_samples() -> None:
    for index in range(3):
        full = generate_building(building_seed(DEMO_SEED, index))
        bsg, hidden = example_building(index)
        sample = encode_building(full, grid=8, samples=1, seed=DEMO_SEED).samples_hidden[0]
        assert _dataset_indices(full, hidden) == sample.tolist()
        assert sum(b.count for room in bsg.rooms for b in room.blind) == len(sample) > 0
        assert [len(room.objects) for room in bsg.rooms] == [
            len(room.objects) - len(hidden.get(room.id, ())) for room in full.rooms
        ]


def test_choose_hidden_counts() -> None:
    rng = np.random.default_rng(0)
    for n in range(2, 30):
        for _ in range(20):
            chosen = choose_hidden(n, rng)
            assert 1 <= len(chosen) <= np.ceil(MAX_HIDDEN_FRACTION * n)
            assert len(set(chosen.tolist())) == len(chosen) and list(chosen) == sorted(chosen) and chosen.max() < n
    assert len(choose_hidden(0, rng)) == 0
