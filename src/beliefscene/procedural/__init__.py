"""Procedural furnished buildings (apartments, houses, offices, schools, hotels, wellness centres): the
embedded default data.

``generate_building(seed)`` draws a building kind (mostly homes), its rooms (counts and areas from
HM3D statistics and published planning guidance, see ``stats.py``), a floor plan along a hallway spine
(``layout.py``), one style shared by all rooms (``style.py``) and furnishes every room by commonsense
rules (``furnish.py``: one rule per room type, in ``rules/``). Everything is drawn from one
``np.random.default_rng(seed)``: the same seed gives the same scene. Coordinates are metres, z up; object
size is (width, depth, height) in the object's frame, the front facing (-sin yaw, cos yaw) (see
``placement.py``).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph
from beliefscene.procedural.furnish import furnish
from beliefscene.procedural.layout import RoomPlan, draw_area, freeze, plan_level
from beliefscene.procedural.placement import Canvas, Item
from beliefscene.procedural.stats import (
    APARTMENT_AREA_SCALE,
    APARTMENT_COUNTS,
    BUILDING_KINDS,
    CEILING,
    HOTEL_COUNTS,
    HOUSE_COUNTS,
    KIND_WEIGHTS,
    OFFICE_COUNTS,
    SCHOOL_COUNTS,
    TWO_LEVEL_HOUSE,
    UPSTAIRS_TYPES,
    WELLNESS_COUNTS,
)
from beliefscene.procedural.style import Style, draw_style

__all__ = ["BUILDING_KINDS", "building_seed", "generate_building", "generate_buildings"]

COUNTS = {
    "apartment": APARTMENT_COUNTS, "house": HOUSE_COUNTS, "office": OFFICE_COUNTS, "school": SCHOOL_COUNTS,
    "hotel": HOTEL_COUNTS, "wellness": WELLNESS_COUNTS,
}  # fmt: skip


def building_seed(seed: int, index: int) -> int:
    """The seed of building ``index`` of a set with master ``seed`` (also of a procedural dataset's buildings)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def _draw_count(rng: np.random.Generator, table: dict[int, float]) -> int:
    values = list(table)
    p = np.array([table[v] for v in values], np.float64)
    return int(values[int(rng.choice(len(values), p=p / p.sum()))])


def draw_rooms(rng: np.random.Generator, kind: str) -> list[tuple[str, float]]:
    """(type, floor area m^2) of every non-hallway room of a building of ``kind`` (a hotel's ``guest_room``
    is a bedroom with its bathroom and entry, split by the layout)."""
    scale = APARTMENT_AREA_SCALE if kind == "apartment" else 1.0
    rooms: list[tuple[str, float]] = []
    for room_type, table in COUNTS[kind].items():
        for _ in range(_draw_count(rng, table)):
            rooms.append((room_type, draw_area(rng, room_type, scale, kind)))
    if kind in ("apartment", "house") and not any(t in ("living_room", "kitchen") for t, _ in rooms):
        rooms.append(("living_room", draw_area(rng, "living_room", scale)))
    return rooms


def _split_levels(rng: np.random.Generator, rooms: list[tuple[str, float]]) -> list[list[tuple[str, float]]]:
    """Ground floor and upper floor of a two-level house (bedrooms and bathrooms upstairs)."""
    upper = [r for r in rooms if r[0] in UPSTAIRS_TYPES]
    lower = [r for r in rooms if r[0] not in UPSTAIRS_TYPES]
    bedrooms = [r for r in upper if r[0] == "bedroom"]
    if len(bedrooms) > 1 and rng.random() < 0.4:  # a guest bedroom stays downstairs
        upper.remove(bedrooms[0])
        lower.append(bedrooms[0])
    if not any(t in ("bathroom", "toilet") for t, _ in lower) and any(t == "bathroom" for t, _ in upper):
        lower.append(("toilet", draw_area(rng, "toilet")))
    return [lower, upper] if upper and lower else [rooms]


def _to_room(plan: RoomPlan, items: list[Item]) -> Room:
    objects = tuple(
        ObjectNode(
            id=f"{plan.id}o{k}",
            label=item.label,
            position=(item.x, item.y, item.z),
            size=(item.w, item.d, item.h),
            yaw=item.yaw,
        )
        for k, item in enumerate(items)
    )
    bounds = Bounds((plan.x0, plan.y0, plan.z0), (plan.x1, plan.y1, plan.z0 + plan.height))
    return Room(id=plan.id, bounds=bounds, type=plan.type, level=plan.level, objects=objects)


def _style_meta(style: Style) -> dict[str, object]:
    return {
        "bed_rule": style.bed_rule,
        "bath": style.bath,
        "counter_l_shape": style.counter_l_shape,
        "class_desk_width": style.class_desk_width,
        "tv_on_wall": style.tv_on_wall,
    }


def generate_building(seed: int, kind: str | None = None) -> SceneGraph:
    """One furnished building; ``kind`` one of ``BUILDING_KINDS``, None = drawn (mostly homes, ``KIND_WEIGHTS``)."""
    rng = np.random.default_rng(seed)
    if kind is None:
        kind = str(BUILDING_KINDS[int(rng.choice(len(BUILDING_KINDS), p=np.array(KIND_WEIGHTS)))])
    elif kind not in BUILDING_KINDS:
        raise ValueError(f"unknown building kind {kind!r} (choose from {', '.join(BUILDING_KINDS)})")
    style = draw_style(rng, kind)
    rooms = draw_rooms(rng, kind)
    levels = _split_levels(rng, rooms) if kind == "house" and rng.random() < TWO_LEVEL_HOUSE else [rooms]
    height = float(rng.uniform(*CEILING[kind]))
    plans: list[RoomPlan] = []
    edges: list[tuple[str, str]] = []
    hall_of_level: list[str] = []
    for level, level_rooms in enumerate(levels):
        z0 = level * (height + 0.3)
        cells, pairs = plan_level(rng, level_rooms, kind, level, z0, height, style.door_width, front_door=level == 0)
        level_plans = freeze(cells, len(plans), level, z0, height)
        edges += [(level_plans[a].id, level_plans[b].id) for a, b in pairs]
        hall_of_level.append(next(p.id for p in level_plans if p.type == "hallway"))
        plans += level_plans
    # the stairs join the first hallway of each level
    edges += list(itertools.pairwise(hall_of_level))
    built = tuple(_to_room(plan, furnish(Canvas(plan), rng, style)) for plan in plans)
    return SceneGraph(
        id=f"procedural-{kind}-{seed}",
        rooms=built,
        source="procedural",
        edges=tuple(edges),
        meta={"kind": kind, "seed": seed, "levels": len(levels), "style": _style_meta(style)},
    )


def generate_buildings(count: int, seed: int = 0) -> Iterator[SceneGraph]:
    """``count`` buildings; building i is ``generate_building(building_seed(seed, i))``."""
    for index in range(count):
        yield generate_building(building_seed(seed, index))
