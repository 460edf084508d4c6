"""Commonsense furnishing: one rule per room type, ``rule(canvas, rng, style)`` (``procedural.rules``).

Every rule first adds the room's doors and windows, then its anchor furniture (bed, counter run,
sofa, desks, toilet ...), then the dependent objects (nightstands, chairs, lamps, cushions) and
decor. Floor objects never overlap and keep clear of door swings; thin wall objects (window, door,
picture, mirror, curtain, towel, clock, wall tv or cabinet) only hang above low furniture.
Classroom boards are left out: no class of the label space is a board (see ``docs``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from beliefscene.procedural.placement import Canvas, Item
from beliefscene.procedural.rules.leisure import bar, changing_room, guest_room, gym, spa
from beliefscene.procedural.rules.living import bedroom, dining_room, kitchen, living_room
from beliefscene.procedural.rules.utility import closet, entryway, garage, hallway, laundry_room
from beliefscene.procedural.rules.washrooms import bathroom, public_toilet, toilet_room
from beliefscene.procedural.rules.work import classroom, library, lounge, meeting_room, office
from beliefscene.procedural.style import Style

Rule = Callable[[Canvas, np.random.Generator, Style], None]

RULES: dict[str, Rule] = {
    "bedroom": bedroom, "kitchen": kitchen, "living_room": living_room, "dining_room": dining_room,
    "bathroom": bathroom, "toilet": toilet_room, "closet": closet, "laundry_room": laundry_room,
    "garage": garage, "hallway": hallway, "entryway": entryway, "office": office,
    "meeting_room": meeting_room, "lounge": lounge, "classroom": classroom, "library": library, "gym": gym,
    "spa": spa, "bar": bar,
}  # fmt: skip
"""Room type -> furnishing rule; ``KIND_RULES`` first."""

KIND_RULES: dict[tuple[str, str], Rule] = {
    ("hotel", "bedroom"): guest_room, ("wellness", "bathroom"): changing_room,
}  # fmt: skip
"""(building kind, room type) -> the rule that replaces the type's own there (toilets of buildings that are not
homes use ``public_toilet``)."""


def furnish(canvas: Canvas, rng: np.random.Generator, style: Style) -> list[Item]:
    """Furnish one room in place and return its items."""
    kind = canvas.plan.type
    rule = KIND_RULES.get((style.kind, kind)) or (public_toilet if style.public and kind == "toilet" else None)
    (rule or RULES.get(kind, hallway))(canvas, rng, style)
    return canvas.items
