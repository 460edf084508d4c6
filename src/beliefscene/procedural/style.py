"""A building's style: the choices shared by all its rooms (each room still varies around them).

Real buildings are furnished consistently (all classrooms of a school alike, one kitchen design
per house); the paper relies on this when it passes context between rooms. One ``Style`` is drawn
per building; rules read it instead of drawing a fresh choice per room. Lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DECOR = ("plant", "vase", "clock", "picture", "mirror", "curtain", "cushion", "book", "lamp", "towel")


@dataclass(frozen=True)
class Style:
    """Per-building furnishing choices (one record; every field is a plain value)."""

    kind: str  # the building kind (``stats.BUILDING_KINDS``): which rule furnishes a room type
    public: bool  # not a home: lobbies, rows of toilets
    scale: float  # furniture width factor
    door_width: float
    window_width: float
    window_sill: float  # m above the floor
    window_height: float
    window_spacing: float  # one window per this many metres of exterior wall
    decor: dict[str, float]  # decor class -> chance per opportunity
    bed_rule: str  # wall choice for the bed head: longest | far_from_door | no_window
    bed_width: float  # double bed width
    two_nightstands: bool
    wardrobe: float  # chance of a wardrobe (cabinet) per bedroom
    sofa_len: float
    armchairs: int
    tv_on_wall: bool
    fireplace: float  # chance per living room
    counter_l_shape: bool
    fridge_first: bool  # refrigerator at the start (else the end) of the counter run
    oven_under_stove: bool
    wall_cabinets: bool
    microwave_on_counter: bool
    eat_in: float  # chance of a table in a kitchen that fits one
    round_table: bool  # dining uses ``table`` (round / small) instead of ``dining_table``
    vanity: bool  # bathroom sink on a counter
    bath: str  # tub | shower | both
    desk_width: float
    desk_depth: float
    desk_wall_rule: str  # window | far_from_door | longest
    class_desk_width: float  # classroom desk (single or double) width
    class_row_gap: float  # free depth between desk rows
    class_aisle: float
    class_front_short: bool  # classroom front on a short wall (else a long wall)
    class_display: bool  # a screen (tv) on the classroom front wall
    chair_depth: float


def draw_style(rng: np.random.Generator, kind: str) -> Style:
    """One random style for a building of ``kind`` (``stats.BUILDING_KINDS``)."""
    home = kind in ("apartment", "house")
    decor_level = float(rng.uniform(0.3, 1.0))
    decor = {name: float(np.clip(decor_level * rng.uniform(0.5, 1.4), 0.05, 0.95)) for name in DECOR}
    if not home and kind != "hotel":  # a hotel's guest rooms are furnished like homes
        for name in ("cushion", "vase", "curtain"):
            decor[name] *= 0.4
    class_desk_width = float(rng.choice([0.6, 0.7, 1.2, 1.3]))
    return Style(
        kind=kind,
        public=not home,
        scale=float(rng.uniform(0.92, 1.08)),
        door_width=float(rng.uniform(0.8, 0.92) if home else rng.uniform(0.9, 1.05)),
        window_width=float(rng.uniform(0.8, 1.8) if home else rng.uniform(1.2, 2.2)),
        window_sill=float(rng.uniform(0.8, 1.0)),
        window_height=float(rng.uniform(1.1, 1.5)),
        window_spacing=float(rng.uniform(2.5, 4.0)),
        decor=decor,
        bed_rule=str(rng.choice(["longest", "far_from_door", "no_window"])),
        bed_width=float(rng.choice([1.4, 1.5, 1.6, 1.8])),
        two_nightstands=bool(rng.random() < 0.75),
        wardrobe=float(rng.uniform(0.3, 0.9)),
        sofa_len=float(rng.uniform(1.8, 2.5)),
        armchairs=int(rng.choice([0, 1, 2], p=[0.3, 0.4, 0.3])),
        tv_on_wall=bool(rng.random() < 0.4),
        fireplace=float(0.45 if kind == "house" and rng.random() < 0.45 else 0.0),
        counter_l_shape=bool(rng.random() < 0.5),
        fridge_first=bool(rng.random() < 0.5),
        oven_under_stove=bool(rng.random() < 0.8),
        wall_cabinets=bool(rng.random() < 0.7),
        microwave_on_counter=bool(rng.random() < 0.7),
        eat_in=float(rng.uniform(0.2, 0.8)),
        round_table=bool(rng.random() < 0.25),
        vanity=bool(rng.random() < 0.65),
        bath=str(rng.choice(["tub", "shower", "both"], p=[0.4, 0.35, 0.25])),
        desk_width=float(rng.uniform(1.1, 1.6)),
        desk_depth=float(rng.uniform(0.6, 0.8)),
        desk_wall_rule=str(rng.choice(["window", "far_from_door", "longest"])),
        class_desk_width=class_desk_width,
        class_row_gap=float(rng.uniform(0.45, 0.7)),
        class_aisle=float(rng.uniform(0.5, 0.9)),
        class_front_short=bool(rng.random() < 0.6),
        class_display=bool(rng.random() < 0.6),
        chair_depth=float(rng.uniform(0.45, 0.55)),
    )
