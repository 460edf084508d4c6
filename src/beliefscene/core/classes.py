"""Facts about each object class, written once: its size, its height, where it stands, what stands on it.

One row per class of ``labels.CLASSES`` (``FACTS``); the sets and maps below are views of the rows, read
by the generator's randomisation (``procedural.realism``: ``FIXED_TO_WALL``), blind-node placement
(``composition.compose``), proposals, the building search (openings are never proposed nor sought) and
the figures (wall objects are drawn thin). A label that is no class (``other``, a raw label) takes the
defaults (``DEFAULT_SIZE_M``, ``DEFAULT_HEIGHT_M``). ``docs/classes.md`` says why each class is here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Size = tuple[float, float, float]
Stands = Literal["floor", "wall", "support"]
"""Where an object of the class usually is: on the floor, on a wall, or on a support (a table, a counter)."""
WallSide = Literal["back", "head"]
"""Which side of a floor object stands against a wall: its ``back`` (the long side, ``size_m[0]``, runs
along the wall: a sofa, a refrigerator) or its ``head`` (the short side: a bed's head, its length
``size_m[0]`` pointing into the room)."""


@dataclass(frozen=True)
class ClassFacts:
    """What is known of one class, before any scene is seen (lengths in metres).

    ``size_m``: typical full size (dx, dy, dz): the bounding box of a predicted spark_dsg node and the size
    prior of a search plan. ``height_m``: typical centre height above the floor where it usually
    ``stands``. ``is_support``: a surface small things stand on (a table, a shelf). ``tabletop_half_m``:
    half the height of an object that may stand on a support (its centre is then the support's top plus
    this), None for one that never does. ``wall_fixture``: fixed to a wall though its footprint is on the
    floor (a shower's head and tray): left where it was built. ``opening``: a door or window, structure
    one walks or looks through, not an object. ``wall_side``: the side a floor object stands against a wall
    with (None: it may stand anywhere on free floor). ``floor_too``: a support-standing class that may also
    stand on the floor when no support is free (a floor lamp, a tv on its stand). ``neighbour_wall``: a wall
    class that stands in a wall shared with a neighbour room where the room has one (True: a door) or in
    one shared with none (False: a window), None: in any wall. ``docs/composition.md``
    (section 2, the support rules) says where each of these comes from.
    """

    size_m: Size
    height_m: float
    stands: Stands = "floor"
    is_support: bool = False
    tabletop_half_m: float | None = None
    wall_fixture: bool = False
    opening: bool = False
    wall_side: WallSide | None = None
    floor_too: bool = False
    neighbour_wall: bool | None = None


FACTS: dict[str, ClassFacts] = {
    "bed": ClassFacts((2.0, 1.6, 0.6), 0.3, wall_side="head"),
    "nightstand": ClassFacts((0.5, 0.45, 0.6), 0.3, is_support=True, wall_side="back"),
    "chest_of_drawers": ClassFacts((1.0, 0.5, 1.0), 0.5, is_support=True, wall_side="back"),
    "cabinet": ClassFacts((0.8, 0.5, 1.0), 0.5, is_support=True, wall_side="back"),
    "shelf": ClassFacts((0.9, 0.35, 1.8), 0.9, is_support=True, wall_side="back"),
    "sofa": ClassFacts((2.0, 0.9, 0.8), 0.4),
    "chair": ClassFacts((0.5, 0.5, 0.9), 0.45),
    "stool": ClassFacts((0.4, 0.4, 0.7), 0.35),
    "bench": ClassFacts((1.2, 0.4, 0.5), 0.25),
    "table": ClassFacts((1.0, 0.6, 0.75), 0.38, is_support=True),
    "dining_table": ClassFacts((1.6, 0.9, 0.75), 0.38, is_support=True),
    "desk": ClassFacts((1.2, 0.6, 0.75), 0.38, is_support=True, wall_side="back"),
    "counter": ClassFacts((2.0, 0.6, 0.9), 0.45, is_support=True, wall_side="back"),
    "tv": ClassFacts((1.1, 0.1, 0.6), 1.0, "support", tabletop_half_m=0.3, wall_side="back", floor_too=True),
    "refrigerator": ClassFacts((0.7, 0.7, 1.8), 0.9, wall_side="back"),
    "stove": ClassFacts((0.6, 0.6, 0.9), 0.45, wall_side="back"),
    "oven": ClassFacts((0.6, 0.6, 0.9), 0.45),
    "microwave": ClassFacts((0.5, 0.4, 0.3), 1.05, "support", tabletop_half_m=0.15),
    "sink": ClassFacts((0.6, 0.5, 0.2), 0.85, wall_side="back"),
    "toilet": ClassFacts((0.4, 0.7, 0.8), 0.4, wall_side="back"),
    "bathtub": ClassFacts((1.7, 0.75, 0.6), 0.3, wall_side="back"),
    "shower": ClassFacts((0.9, 0.9, 2.0), 1.1, wall_fixture=True, wall_side="back"),
    "towel": ClassFacts((0.5, 0.1, 0.8), 1.0, "wall"),
    "mirror": ClassFacts((0.6, 0.05, 0.9), 1.5, "wall"),
    "lamp": ClassFacts((0.4, 0.4, 0.5), 0.8, "support", tabletop_half_m=0.25, floor_too=True),
    "plant": ClassFacts((0.4, 0.4, 0.4), 0.45, "floor", tabletop_half_m=0.2),
    "vase": ClassFacts((0.2, 0.2, 0.3), 0.9, "support", tabletop_half_m=0.15),
    "book": ClassFacts((0.2, 0.15, 0.06), 0.8, "support", tabletop_half_m=0.03),
    "clock": ClassFacts((0.3, 0.05, 0.3), 1.8, "wall", tabletop_half_m=0.1),
    "picture": ClassFacts((0.8, 0.05, 0.6), 1.6, "wall"),
    "curtain": ClassFacts((1.5, 0.1, 2.2), 1.3, "wall"),
    "cushion": ClassFacts((0.45, 0.45, 0.15), 0.5),
    "fireplace": ClassFacts((1.5, 0.5, 1.0), 0.5, wall_side="back"),
    "window": ClassFacts((1.2, 0.1, 1.2), 1.4, "wall", opening=True, neighbour_wall=False),
    "door": ClassFacts((0.9, 0.1, 2.1), 1.0, "wall", opening=True, neighbour_wall=True),
}
"""The facts of every class of ``labels.CLASSES``, in its order."""

DEFAULT_SIZE_M: Size = (0.5, 0.5, 0.5)
DEFAULT_HEIGHT_M = 0.5
"""Size and centre height of an object whose label is no class."""

CLASS_SIZE_M: dict[str, Size] = {name: facts.size_m for name, facts in FACTS.items()}
CLASS_HEIGHT_M: dict[str, float] = {name: facts.height_m for name, facts in FACTS.items()}

TABLETOP_HALF_HEIGHT_M: dict[str, float] = {
    name: facts.tabletop_half_m for name, facts in FACTS.items() if facts.tabletop_half_m is not None
}
"""The classes that may stand on a support, and half their height."""

SUPPORT_CLASSES = frozenset(name for name, facts in FACTS.items() if facts.is_support)
"""Surfaces small things stand on (placement lifts a table-top blind node onto one)."""

WALL_MOUNTED = frozenset(name for name, facts in FACTS.items() if facts.stands == "wall")
"""Classes on the walls: no floor furniture (placement's beside rule), drawn thin on floor plans."""

FIXED_TO_WALL = WALL_MOUNTED | {name for name, facts in FACTS.items() if facts.wall_fixture}
"""Classes that stay where they were built: the wall-mounted ones and the wall fixtures (ProcTHOR's
``onWall`` flag, mirror, towel rail, clock and shower head added). The procedural randomisation moves
every other floor object."""

OPENINGS = frozenset(name for name, facts in FACTS.items() if facts.opening)
"""Doors and windows: structure, never proposed, never a search target, blocking no placement."""

AGAINST_WALL = frozenset(name for name, facts in FACTS.items() if facts.wall_side is not None)
"""Floor classes that stand with one side against a wall (``ClassFacts.wall_side``)."""

OTHER_CLASSES = ("vase", "book", "plant", "lamp", "cushion", "towel")
"""The small-object classes whose mean map stands for a label that is no class (``labels.OTHER``: a
bottle, a teddy bear, a fire extinguisher): most often a small loose thing, found where small things
stand (tables, counters, shelves, beds), not where the big furniture is. In this order (the mean's)."""
