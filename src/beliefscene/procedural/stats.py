"""Room statistics of the procedural buildings, with where each figure comes from.

Home figures are rounded from ``beliefscene lab derive-room-stats`` run on the 50 HM3D-Semantics homes
of ``../shared/data/hm3d-rooms`` (712 rooms; a mixed label such as "kitchen/living room" counts as
its first type, areas use single-type labels only; HM3D's "utility room" is our ``laundry_room``)
and cross-checked with the Matterport3D house 17DRP5sb8fy (10 regions). Office and school figures come from published
planning guidance (private office 9-15 m^2, meeting room 15-30 m^2, classroom 50-70 m^2 for
20-30 pupils, school corridors 2.4-3.6 m wide). Hotel figures are rounded from published hotel planning
guidance (Lawson / Neufert-style tables: a guest room 3.5-3.9 m wide, 5.8-8.7 m deep with its bathroom
and entry lobby, 20-34 m^2 gross; bathroom 1.9-2.2 m by 2.15-2.65 m, 4-6 m^2; 3.6 m the efficient
width, 3.0 m the least; adjacent bathrooms mirrored about a shared duct; ceilings 2.5-3 m). Gym and spa
figures are rounded from Sport England's *Fitness and Exercise Spaces* design guidance (2008) and
commercial sauna sizes (club saunas 1.8 x 1.5 m to 2.4 x 3.7 m). Areas are in m^2, lengths in metres.
"""

from __future__ import annotations

BUILDING_KINDS: tuple[str, ...] = ("apartment", "house", "office", "school", "hotel", "wellness")
KIND_WEIGHTS: tuple[float, ...] = (0.45, 0.40, 0.04, 0.04, 0.04, 0.03)
"""How often each kind is drawn when none is asked for: mostly homes (the model's target, 85 %); a hotel
floor and a wellness centre (gym, spa, changing rooms) bring the room types homes lack. The homes' share
and place come first, so a seed that drew a home still draws the same home."""

AREA_QUANTILES: dict[str, tuple[float, float, float]] = {
    # HM3D p10 / p50 / p90 floor area per room type (m^2)
    "bedroom": (9.8, 15.8, 26.8),
    "bathroom": (3.0, 5.5, 11.7),
    "living_room": (13.0, 23.7, 48.6),
    "kitchen": (10.4, 15.8, 30.0),
    "toilet": (1.2, 2.1, 3.8),
    "closet": (1.6, 3.8, 12.9),
    "office": (9.7, 12.8, 37.5),
    "laundry_room": (3.4, 6.3, 13.5),
    "dining_room": (9.7, 15.3, 22.0),
    "garage": (16.3, 24.4, 67.4),
    # MP3D 17DRP5sb8fy entryway 7.9 m^2; published foyers 4-12 m^2
    "entryway": (4.0, 7.0, 12.0),
    # published planning guidance (offices and schools)
    "meeting_room": (14.0, 20.0, 32.0),
    "lounge": (14.0, 22.0, 40.0),
    "classroom": (48.0, 58.0, 70.0),
    "library": (60.0, 90.0, 140.0),
    # hotel and wellness guidance (see the module doc)
    "guest_room": (20.0, 26.0, 34.0),  # a hotel room with its bathroom and entry lobby (gross)
    "bar": (30.0, 50.0, 90.0),
    "gym": (50.0, 100.0, 200.0),  # a fitness suite or an exercise studio
    "spa": (4.0, 10.0, 30.0),  # sauna / steam room 3-9, treatment room 9-15, relaxation room 20-40
}
"""Floor area quantiles; rooms draw a log-normal area through p50 and p90, clipped to [0.7 p10, 1.2 p90]."""

KIND_AREAS: dict[str, dict[str, tuple[float, float, float]]] = {
    "hotel": {
        "entryway": (25.0, 45.0, 90.0),  # the lobby with its reception desk
        "dining_room": (35.0, 60.0, 100.0),  # the breakfast room, 1.2-1.5 m^2 a seat
        "gym": (20.0, 35.0, 60.0),  # a hotel's fitness room
        "meeting_room": (20.0, 35.0, 60.0),
        "toilet": (6.0, 10.0, 16.0),  # public toilets by the lobby: two or three cubicles and basins
        "closet": (6.0, 10.0, 18.0),  # linen, luggage and housekeeping stores
    },
    "wellness": {
        "entryway": (15.0, 25.0, 45.0),  # the reception foyer
        "bathroom": (15.0, 28.0, 45.0),  # a changing room with showers and toilets
        "bar": (20.0, 35.0, 60.0),  # the cafe / juice bar by the foyer
        "toilet": (6.0, 10.0, 16.0),
        "closet": (6.0, 10.0, 18.0),  # equipment and towel stores
    },
}
"""Areas of a room type that differ in a building kind from ``AREA_QUANTILES`` (same use)."""

GUEST_BATH: dict[str, tuple[float, float]] = {"width": (1.9, 2.2), "depth": (2.15, 2.65)}
"""A hotel guest room's bathroom (m): its side along the corridor and its depth from it; the rest of the
front is the room's entry lobby, the bedroom spans the back (the window side)."""

MIN_WIDTH: dict[str, float] = {
    "bedroom": 2.6, "bathroom": 1.6, "living_room": 3.2, "kitchen": 2.2, "toilet": 1.0, "closet": 1.0,
    "office": 2.4, "laundry_room": 1.6, "dining_room": 2.8, "garage": 3.0, "entryway": 1.6,
    "meeting_room": 3.0, "lounge": 3.2, "classroom": 6.0, "library": 6.0, "guest_room": 3.4, "bar": 4.0,
    "gym": 5.0, "spa": 1.8,
}  # fmt: skip
"""Smallest side a room of each type gets (m); HM3D p10 aspect ratios are about 1.0-1.2."""

HOUSE_COUNTS: dict[str, dict[int, float]] = {
    # HM3D rooms per home (mean): bedroom 3.00 (1-6), bathroom 2.18, toilet 0.92, kitchen 1.12,
    # living 1.22, closet 0.74, office 0.56, utility 0.46, dining 0.40, garage 0.26
    "bedroom": {1: 0.05, 2: 0.2, 3: 0.38, 4: 0.24, 5: 0.1, 6: 0.03},
    "bathroom": {1: 0.22, 2: 0.44, 3: 0.24, 4: 0.1},
    "toilet": {0: 0.38, 1: 0.45, 2: 0.17},
    "kitchen": {1: 0.9, 2: 0.1},
    "living_room": {0: 0.12, 1: 0.6, 2: 0.28},
    "closet": {0: 0.52, 1: 0.3, 2: 0.14, 3: 0.04},
    "office": {0: 0.54, 1: 0.36, 2: 0.1},
    "laundry_room": {0: 0.58, 1: 0.42},
    "dining_room": {0: 0.6, 1: 0.4},
    "garage": {0: 0.78, 1: 0.22},
    "entryway": {0: 0.5, 1: 0.5},
}
"""Rooms per house: HM3D homes (mostly houses) are the source; entryway from MP3D (HM3D has none)."""

APARTMENT_COUNTS: dict[str, dict[int, float]] = {
    # published apartment mixes: studio/1-bed to 3-bed units, one bathroom per one or two bedrooms
    "bedroom": {1: 0.35, 2: 0.4, 3: 0.2, 4: 0.05},
    "bathroom": {1: 0.65, 2: 0.35},
    "toilet": {0: 0.7, 1: 0.3},
    "kitchen": {1: 1.0},
    "living_room": {0: 0.05, 1: 0.95},
    "closet": {0: 0.6, 1: 0.35, 2: 0.05},
    "office": {0: 0.75, 1: 0.25},
    "laundry_room": {0: 0.8, 1: 0.2},
    "dining_room": {0: 0.75, 1: 0.25},
    "entryway": {0: 0.55, 1: 0.45},
}
"""Rooms per apartment; apartment areas are HM3D areas times ``APARTMENT_AREA_SCALE``."""

APARTMENT_AREA_SCALE = 0.82
"""Apartments' rooms are smaller than the (mostly suburban) HM3D homes'."""

OFFICE_COUNTS: dict[str, dict[int, float]] = {
    "office": {4: 0.15, 6: 0.3, 8: 0.3, 10: 0.15, 14: 0.1},
    "meeting_room": {1: 0.5, 2: 0.35, 3: 0.15},
    "toilet": {1: 0.3, 2: 0.7},
    "lounge": {1: 1.0},
    "kitchen": {0: 0.7, 1: 0.3},
    "closet": {0: 0.3, 1: 0.5, 2: 0.2},
    "entryway": {1: 1.0},
}
"""Rooms per office building (one floor)."""

SCHOOL_COUNTS: dict[str, dict[int, float]] = {
    "classroom": {4: 0.2, 6: 0.35, 8: 0.3, 10: 0.15},
    "toilet": {2: 1.0},
    "office": {1: 0.5, 2: 0.5},
    "lounge": {1: 1.0},
    "library": {0: 0.6, 1: 0.4},
    "closet": {1: 0.6, 2: 0.4},
    "entryway": {1: 1.0},
}
"""Rooms per school building (one floor; boys' and girls' toilets)."""

HOTEL_COUNTS: dict[str, dict[int, float]] = {
    "guest_room": {6: 0.15, 8: 0.25, 10: 0.3, 12: 0.2, 16: 0.1},
    "entryway": {1: 1.0},
    "bar": {0: 0.3, 1: 0.7},
    "dining_room": {0: 0.4, 1: 0.6},
    "gym": {0: 0.5, 1: 0.5},
    "meeting_room": {0: 0.7, 1: 0.3},
    "toilet": {1: 0.4, 2: 0.6},
    "office": {1: 1.0},  # the back office behind reception
    "closet": {1: 0.6, 2: 0.4},  # linen and luggage stores
}
"""Rooms of a hotel's ground floor: guest rooms (each a bedroom, its bathroom and entry) and the public rooms."""

WELLNESS_COUNTS: dict[str, dict[int, float]] = {
    "gym": {1: 0.35, 2: 0.45, 3: 0.2},  # fitness suite, exercise studios
    "spa": {1: 0.2, 2: 0.35, 3: 0.3, 4: 0.15},  # saunas, steam and treatment rooms, relaxation room
    "bathroom": {2: 1.0},  # two changing rooms
    "entryway": {1: 1.0},
    "bar": {0: 0.5, 1: 0.5},
    "toilet": {0: 0.4, 1: 0.6},
    "office": {1: 0.7, 2: 0.3},
    "closet": {1: 0.6, 2: 0.4},
}
"""Rooms of a wellness centre (a gym with a spa; one floor)."""

HALL_WIDTH: dict[str, tuple[float, float]] = {
    "apartment": (1.0, 1.4), "house": (1.0, 1.6), "office": (1.6, 2.4), "school": (2.4, 3.6),
    "hotel": (1.5, 1.9), "wellness": (1.8, 2.6),
}  # fmt: skip
"""Hallway (spine) width range per building kind (m); HM3D hallways: p50 9.5 m^2, aspect 1.6-3.4."""

HALL_SEGMENT_MAX: dict[str, float] = {
    "apartment": 7.0, "house": 7.0, "office": 12.0, "school": 14.0, "hotel": 14.0, "wellness": 12.0,
}  # fmt: skip
"""Longer spines are cut into several hallway rooms (HM3D homes have 2.4 hallways on average)."""

CEILING: dict[str, tuple[float, float]] = {
    "apartment": (2.4, 2.7), "house": (2.4, 2.9), "office": (2.7, 3.0), "school": (3.0, 3.4),
    "hotel": (2.5, 2.9), "wellness": (2.8, 3.4),
}  # fmt: skip
"""Ceiling height range (m); HM3D room heights p10 2.1, p50 2.5, p90 3.1; MP3D 2.2-2.6."""

TWO_LEVEL_HOUSE = 0.4
"""Share of houses with an upper floor (bedrooms upstairs); HM3D has many two-storey homes."""

UPSTAIRS_TYPES: frozenset[str] = frozenset({"bedroom", "bathroom", "closet", "office"})
"""Room types that move to the upper floor of a two-level house (one bedroom may stay down)."""
