"""Room adjacency from XY boxes: the all-pairs computation equals ``rooms_adjacent`` pair by pair."""

from __future__ import annotations

import numpy as np

from beliefscene.core.scene import Bounds, Room
from beliefscene.io.common import adjacency_edges, rooms_adjacent


def _rooms(seed: int, n: int) -> list[Room]:
    """Rooms on a 4 m grid, some touching, some meeting at a corner, some apart, on two levels, with
    box corners on the exact thresholds (0.3 m gap, 0.3 m shared wall) and a NaN box."""
    rng = np.random.default_rng(seed)
    rooms = []
    for i in range(n):
        x0 = 4.0 * (i % 5) + float(rng.choice([0.0, 0.3, -0.3, 0.2, 3.7]))
        y0 = 4.0 * (i // 5) + float(rng.choice([0.0, 0.3, 3.7, 0.1]))
        size = (float(rng.choice([4.0, 3.7, 4.3, 0.3])), float(rng.choice([4.0, 3.7, 4.3])))
        rooms.append(
            Room(f"r{i}", Bounds((x0, y0, 0.0), (x0 + size[0], y0 + size[1], 2.5)), level=int(rng.integers(0, 2)))
        )
    rooms.append(Room("nan", Bounds((float("nan"), 0.0, 0.0), (4.0, 4.0, 2.5))))
    return rooms


def test_adjacency_edges_equal_rooms_adjacent_of_every_pair() -> None:
    for seed in range(5):
        rooms = _rooms(seed, 24)
        expected = tuple((a.id, b.id) for i, a in enumerate(rooms) for b in rooms[i + 1 :] if rooms_adjacent(a, b))
        assert adjacency_edges(rooms) == expected
        assert len(expected) > 5
        wide = tuple((a.id, b.id) for i, a in enumerate(rooms) for b in rooms[i + 1 :] if rooms_adjacent(a, b, 1.0))
        assert adjacency_edges(rooms, 1.0) == wide
    assert adjacency_edges(rooms[:1]) == () == adjacency_edges([])


def test_the_sweep_finds_every_adjacent_pair_of_a_large_random_building() -> None:
    """Random boxes of every size, many overlapping in x (the sweep's worst case), equal to the pairwise test."""
    rng = np.random.default_rng(7)
    lo = rng.uniform(0, 40, (300, 2)).round(1)
    size = rng.choice([0.2, 1.0, 3.0, 4.0, 25.0], (300, 2))
    rooms = [Room(f"r{i}", Bounds((x, y, 0.0), (x + w, y + h, 2.5)), level=int(i % 2))
             for i, ((x, y), (w, h)) in enumerate(zip(lo, size, strict=True))]  # fmt: skip
    expected = tuple((a.id, b.id) for i, a in enumerate(rooms) for b in rooms[i + 1 :] if rooms_adjacent(a, b))
    assert len(expected) > 100
    assert adjacency_edges(rooms) == expected
