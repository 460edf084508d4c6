"""Procedural buildings: reproducible, geometrically valid, commonsense furnished, styled per building."""

from __future__ import annotations

import math
from collections import Counter
from functools import lru_cache

import pytest

from beliefscene.core.errors import Issues
from beliefscene.core.labels import CLASSES, ROOM_TYPES
from beliefscene.core.scene import ObjectNode, Room, SceneGraph
from beliefscene.io.scene_json import validate_scene
from beliefscene.procedural import BUILDING_KINDS, building_seed, generate_building, generate_buildings
from beliefscene.procedural.stats import KIND_WEIGHTS

WALL_CLASSES = {"door", "window", "curtain", "picture", "mirror", "towel", "clock"}


@lru_cache(maxsize=1)
def buildings() -> tuple[SceneGraph, ...]:
    return tuple(generate_buildings(200, seed=7))


def corners(obj: ObjectNode) -> list[tuple[float, float]]:
    assert obj.size is not None
    w, d = obj.size[0], obj.size[1]
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    x, y = obj.position[:2]
    return [(x + u * c - v * s, y + u * s + v * c) for u in (-w / 2, w / 2) for v in (-d / 2, d / 2)]


def box(obj: ObjectNode) -> tuple[float, float, float, float]:
    pts = corners(obj)
    return min(p[0] for p in pts), min(p[1] for p in pts), max(p[0] for p in pts), max(p[1] for p in pts)


def floor_objects(room: Room) -> list[ObjectNode]:
    """Furniture standing on the floor (thin wall objects excluded)."""
    assert room.bounds is not None
    z0 = room.bounds.min[2]
    return [
        o
        for o in room.objects
        if o.label not in WALL_CLASSES and o.size is not None and o.position[2] - o.size[2] / 2 < z0 + 0.02
    ]


def gap(a: ObjectNode, b: ObjectNode) -> float:
    """Distance (m) between two axis-aligned footprints (0 when they touch or overlap)."""
    ax0, ay0, ax1, ay1 = box(a)
    bx0, by0, bx1, by1 = box(b)
    return math.hypot(max(0.0, bx0 - ax1, ax0 - bx1), max(0.0, by0 - ay1, ay0 - by1))


def rooms_of(kind: str) -> list[Room]:
    return [r for s in buildings() for r in s.rooms if r.type == kind]


def test_reproducible_and_seeds_differ() -> None:
    a, b = generate_building(123), generate_building(123)
    assert a == b
    assert generate_building(124) != a
    third = list(generate_buildings(3, seed=5))[2]
    assert generate_building(building_seed(5, 2)) == third


@pytest.mark.parametrize("kind", BUILDING_KINDS)
def test_kinds_validate_strictly(kind: str) -> None:
    scene = generate_building(11, kind)
    assert scene.meta["kind"] == kind
    validate_scene(scene, "<procedural>", Issues(strict=True))
    ids = {r.id for r in scene.rooms}
    assert all(a in ids and b in ids for a, b in scene.edges)
    assert all(r.type in ROOM_TYPES for r in scene.rooms)


def test_unknown_kind_rejected() -> None:
    with pytest.raises(ValueError):
        generate_building(0, "castle")


def test_objects_inside_rooms_and_labels_known() -> None:
    for scene in buildings()[:80]:
        validate_scene(scene, "<procedural>", Issues(strict=True))
        for room in scene.rooms:
            (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
            for obj in room.objects:
                assert obj.label in CLASSES
                for x, y in corners(obj):
                    assert x0 - 1e-3 <= x <= x1 + 1e-3 and y0 - 1e-3 <= y <= y1 + 1e-3, (scene.id, room.id, obj)


def test_floor_furniture_does_not_overlap() -> None:
    for scene in buildings()[:80]:
        for room in scene.rooms:
            objs = floor_objects(room)
            for i, a in enumerate(objs):
                ax0, ay0, ax1, ay1 = box(a)
                for b in objs[i + 1 :]:
                    bx0, by0, bx1, by1 = box(b)
                    overlap_x = min(ax1, bx1) - max(ax0, bx0)
                    overlap_y = min(ay1, by1) - max(ay0, by0)
                    assert overlap_x <= 1e-6 or overlap_y <= 1e-6, (scene.id, room.id, a, b)


def test_bathrooms_have_toilet_and_sink() -> None:
    rooms = rooms_of("bathroom")
    assert len(rooms) > 50
    for room in rooms:
        labels = {o.label for o in room.objects}
        assert {"toilet", "sink"} <= labels, room.id


def test_bedrooms_have_bed_with_nightstand_beside() -> None:
    rooms = rooms_of("bedroom")
    assert len(rooms) > 100
    for room in rooms:
        beds = [o for o in room.objects if o.label == "bed"]
        stands = [o for o in room.objects if o.label == "nightstand"]
        assert beds and stands, room.id
        assert min(gap(b, n) for b in beds for n in stands) <= 0.3


def test_stove_apart_from_refrigerator() -> None:
    checked = 0
    for room in rooms_of("kitchen"):
        stoves = [o for o in room.objects if o.label == "stove"]
        fridges = [o for o in room.objects if o.label == "refrigerator"]
        for s in stoves:
            for f in fridges:
                checked += 1
                assert math.dist(s.position[:2], f.position[:2]) >= 0.9, room.id
                assert gap(s, f) >= 0.3
    assert checked > 50


def test_room_type_distribution_of_homes() -> None:
    counts: Counter[str] = Counter()
    homes = 0
    for i in range(300):
        scene = generate_building(building_seed(1, i), "house" if i % 2 else "apartment")
        homes += 1
        counts.update(r.type for r in scene.rooms if r.type is not None and r.type != "hallway")
    bedrooms = counts["bedroom"] / homes
    assert counts.most_common(1)[0][0] == "bedroom"
    assert 2.0 <= bedrooms <= 3.0  # HM3D homes 3.0, apartments fewer
    assert 1.3 <= counts["bathroom"] / homes <= 2.3
    assert 0.95 <= counts["kitchen"] / homes <= 1.15
    assert counts["bathroom"] > counts["living_room"] > counts["dining_room"] > counts["garage"]


def test_most_classes_appear() -> None:
    seen = {o.label for s in buildings() for r in s.rooms for o in r.objects}
    assert len(seen) >= 30, sorted(set(CLASSES) - seen)


def test_classrooms_of_a_school_share_their_style() -> None:
    desk_sizes = []
    for seed in range(4):
        school = generate_building(seed, "school")
        sizes = set()
        for room in school.rooms:
            if room.type != "classroom":
                continue
            desks = [o for o in room.objects if o.label == "desk"]
            assert desks
            student = Counter(round(o.size[0], 3) for o in desks if o.size is not None).most_common(1)[0][0]
            sizes.add(student)
        assert len(sizes) == 1  # every classroom uses the school's desk model
        desk_sizes.append(sizes.pop())
    assert len(set(desk_sizes)) > 1  # but schools differ


def _reachable(scene: SceneGraph) -> set[str]:
    """Rooms reached from the first room through the building's doors and passages."""
    neighbours: dict[str, set[str]] = {r.id: set() for r in scene.rooms}
    for a, b in scene.edges:
        neighbours[a].add(b)
        neighbours[b].add(a)
    seen, todo = {scene.rooms[0].id}, [scene.rooms[0].id]
    while todo:
        for n in neighbours[todo.pop()] - seen:
            seen.add(n)
            todo.append(n)
    return seen


@pytest.mark.parametrize("kind", ["hotel", "wellness"])
def test_new_kinds_are_connected_reproducible_and_hold_their_room_types(kind: str) -> None:
    for seed in range(6):
        scene = generate_building(seed, kind)
        assert scene == generate_building(seed, kind)
        validate_scene(scene, "<procedural>", Issues(strict=True))
        assert _reachable(scene) == {r.id for r in scene.rooms}, (kind, seed)
        types = Counter(r.type for r in scene.rooms)
        assert types["entryway"] == 1  # the lobby / reception
        if kind == "hotel":
            assert types["bedroom"] >= 6 and types["bathroom"] >= types["bedroom"]
        else:
            assert types["gym"] >= 1 and types["spa"] >= 1 and types["bathroom"] == 2
    assert generate_building(1, kind) != generate_building(2, kind)


def test_a_hotel_guest_room_is_entered_through_its_own_lobby() -> None:
    scene = generate_building(3, "hotel")
    rooms = {r.id: r for r in scene.rooms}
    links: dict[str, set[str]] = {r: set() for r in rooms}
    for a, b in scene.edges:
        links[a].add(rooms[b].type or "")
        links[b].add(rooms[a].type or "")
    for room in scene.rooms:
        if room.type == "bedroom":  # corridor -> entry (a small hallway) -> bedroom, bathroom off the entry
            assert links[room.id] == {"hallway"}
            assert {"bed", "nightstand"} <= {o.label for o in room.objects}


def test_gyms_spas_and_bars_hold_what_such_rooms_hold() -> None:
    scenes = [generate_building(seed, kind) for seed in range(8) for kind in ("hotel", "wellness")]
    rooms = [r for s in scenes for r in s.rooms]
    gyms = [{o.label for o in r.objects} for r in rooms if r.type == "gym"]
    bars = [{o.label for o in r.objects} for r in rooms if r.type == "bar"]
    saunas = [r for r in rooms if r.type == "spa" and r.bounds.size[0] * r.bounds.size[1] < 9.0]
    changing = [{o.label for o in r.objects} for s in scenes if s.meta["kind"] == "wellness"
                for r in s.rooms if r.type == "bathroom"]  # fmt: skip
    assert len(gyms) >= 8 and all({"bench", "mirror"} <= g for g in gyms)
    assert len(bars) >= 4 and all({"counter", "stool"} <= b for b in bars)
    assert saunas and all(any(o.label == "bench" for o in r.objects) for r in saunas)
    assert all({"shower", "toilet", "sink", "bench"} <= c for c in changing)


def test_homes_stay_the_model_target() -> None:
    assert sum(KIND_WEIGHTS[:2]) >= 0.8 and min(KIND_WEIGHTS) > 0.0
    kinds = Counter(s.meta["kind"] for s in buildings())
    assert kinds["apartment"] + kinds["house"] >= 0.75 * len(buildings())
    assert kinds["hotel"] > 0 and kinds["wellness"] > 0
