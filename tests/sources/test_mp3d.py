"""Matterport3D ``.house`` loader: a hand-written excerpt with exact values, and the real house when present."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.io.common import canonical_yaw, rooms_adjacent
from beliefscene.io.mp3d import load_house, object_box

TINY = Path(__file__).resolve().parents[1] / "fixtures" / "tiny.house"


def _load_tiny(issues: Issues | None = None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeliefSceneWarning)
        return load_house(TINY, issues)


def test_tiny_rooms_types_bounds_polygons_and_edges():
    scene = _load_tiny()
    assert scene.id == "tiny" and scene.source == "mp3d"
    assert [(r.id, r.type, r.level) for r in scene.rooms] == [
        ("r0", "bedroom", 0),
        ("r1", "kitchen", 0),
        ("r2", "bathroom", 0),
    ]
    assert scene.rooms[2].bounds.min == (0.0, 4.2, 0.0) and scene.rooms[2].bounds.max == (3.0, 6.0, 2.4)
    assert scene.rooms[0].polygon == ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
    assert scene.rooms[2].polygon is None  # no S/V lines for region 2
    # r0|r1 share the wall x = 4; r2 lies 0.2 m above r0; r1 and r2 are 1 m apart
    assert scene.edges == (("r0", "r1"), ("r0", "r2"))


def test_tiny_objects_labels_sizes_and_yaw():
    scene = _load_tiny()
    objects = {o.id: o for room in scene.rooms for o in room.objects}
    assert sorted(objects) == ["o0", "o1", "o2", "o3", "o4", "o5"]  # o6 (region -1), o7 (category -1) skipped
    bed = objects["o0"]
    assert (bed.label, bed.position, bed.size, bed.yaw) == ("bed", (2.0, 2.0, 0.5), (2.0, 1.6, 1.0), 0.0)
    # a0 is vertical; a1 at 30 degrees carries radius 0.3 -> footprint 0.6 x 0.4 at yaw pi/6
    cabinet = objects["o1"]
    assert cabinet.label == "cabinet" and cabinet.raw_label == "kitchen cabinet"
    assert cabinet.size == pytest.approx((0.6, 0.4, 1.0)) and cabinet.yaw == pytest.approx(math.pi / 6)
    # a0 at 120 degrees (radius 0.3), a1 vertical: the same box as yaw 30 degrees with the sides swapped
    turned = objects["o2"]
    assert turned.size == pytest.approx((0.4, 0.6, 1.0)) and turned.yaw == pytest.approx(math.pi / 6)
    assert objects["o3"].label == "light"  # raw "light" is known and ignored: no fallback to mpcat40 "lighting"
    assert objects["o4"].label == "sofa" and objects["o4"].raw_label == "sofa set"  # raw unknown -> mpcat40 sofa
    assert objects["o5"].label == "bottle"  # unknown everywhere: kept with its raw name


def test_tiny_skips_are_reported_and_unknown_labels_counted():
    issues = Issues()
    with pytest.warns(BeliefSceneWarning) as caught:
        load_house(TINY, issues)
    assert issues.counts == {"object without region": 1, "object without category": 1}
    assert dict(issues.unknown_labels) == {"bottle": 1}
    messages = [str(w.message) for w in caught]
    assert any("tiny.house (line 29, object 6)" in m and "no region" in m for m in messages)


def test_tiny_strict_raises_on_first_skip():
    with pytest.raises(BeliefSceneError, match=r"tiny\.house \(line 29, object 6\)"):
        load_house(TINY, Issues(strict=True))


def test_object_box_picks_vertical_axis():
    # a vertical axis given first, footprint axes along y and -x
    centre, size, yaw = object_box([1, 2, 3, 0, 0, 1, 0, 1, 0, 0.5, 0.25, 0.1])
    assert centre == (1, 2, 3)
    assert size == pytest.approx((0.2, 0.5, 1.0)) and yaw == 0.0


def test_canonical_yaw_range_and_swap():
    assert canonical_yaw(math.pi / 2, 1.0, 2.0) == pytest.approx((0.0, 2.0, 1.0))
    assert canonical_yaw(math.pi, 1.0, 2.0) == pytest.approx((0.0, 1.0, 2.0))
    yaw, dx, dy = canonical_yaw(-math.pi / 4, 1.0, 2.0)
    assert yaw == pytest.approx(math.pi / 4) and (dx, dy) == (2.0, 1.0)


def test_rooms_meeting_at_a_corner_are_not_adjacent():
    from beliefscene.core.scene import Bounds, Room

    a = Room("a", Bounds((0, 0, 0), (4, 4, 2.5)))
    corner = Room("b", Bounds((4.1, 4.1, 0), (6, 6, 2.5)))
    upstairs = Room("c", Bounds((0, 0, 3), (4, 4, 5.5)), level=1)
    assert not rooms_adjacent(a, corner)
    assert not rooms_adjacent(a, upstairs)


def test_real_house(shared_data: Path):
    path = shared_data / "mp3d" / "17DRP5sb8fy.house"
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match="line 2660, object 8"):
        scene = load_house(path, issues)
    types = sorted(r.type or "" for r in scene.rooms)
    assert types == sorted(
        ["bedroom", "bathroom", "toilet", "bathroom", "tv_room", "dining_room", "entryway", "living_room",
         "family_room", "kitchen"]
    )  # fmt: skip
    assert scene.id == "17DRP5sb8fy"
    assert scene.num_objects == 187 - 1  # object 8 has category -1
    assert issues.counts == {"object without category": 1}
    assert all(r.polygon is not None and len(r.polygon) >= 4 for r in scene.rooms)
    labels = [o.label for r in scene.rooms for o in r.objects]
    assert labels.count("bed") == 2 and labels.count("toilet") == 2 and labels.count("cushion") == 16
    assert len(scene.edges) >= len(scene.rooms) - 1  # one connected floor
