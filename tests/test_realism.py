"""Domain randomisation of procedural buildings (``sources.procedural.realism``)."""

from dataclasses import replace

import numpy as np

from beliefscene.procedural import generate_building
from beliefscene.procedural.realism import DEFAULT_REALISM, randomise


def _mid_room_share(scenes, label: str) -> float:
    flags = []
    for scene in scenes:
        for room in scene.rooms:
            (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
            for o in room.objects:
                if o.label == label:
                    u, v = (o.position[0] - x0) / (x1 - x0), (o.position[1] - y0) / (y1 - y0)
                    flags.append(min(u, 1 - u, v, 1 - v) > 0.2)
    return float(np.mean(flags))


def test_randomise_is_seeded_and_keeps_objects_inside_their_rooms() -> None:
    scene = generate_building(7)
    a = randomise(scene, np.random.default_rng(1))
    b = randomise(scene, np.random.default_rng(1))
    assert a == b and a != scene
    assert scene == generate_building(7)  # the input is not changed
    for room in a.rooms:
        for o in room.objects:
            assert room.bounds.contains_xy(o.position[0], o.position[1]), (room.id, o)


def test_sparse_annotation_keeps_a_few_objects_of_a_few_classes() -> None:
    realism = replace(DEFAULT_REALISM, sparse_annotation=1.0, objects_per_room=0.0, single_room=0.0)
    scene = generate_building(3)
    sparse = randomise(scene, np.random.default_rng(0), realism)
    assert len(sparse.rooms) == len(scene.rooms)
    assert all(len(room.objects) <= 1 for room in sparse.rooms)
    assert sparse.num_objects < scene.num_objects


def test_single_room_buildings() -> None:
    realism = replace(DEFAULT_REALISM, single_room=1.0)
    one = randomise(generate_building(5), np.random.default_rng(0), realism)
    assert len(one.rooms) == 1 and one.edges == ()


def test_furniture_stands_away_from_walls_as_in_real_rooms() -> None:
    plain = [generate_building(seed) for seed in range(40)]
    varied = [randomise(scene, np.random.default_rng(i)) for i, scene in enumerate(plain)]
    for label in ("sofa", "refrigerator"):
        assert _mid_room_share(plain, label) < 0.1
        assert _mid_room_share(varied, label) > 0.2
