"""Pieces every room rule uses: furniture against a wall, a shelf of books, the decor at the style's rates,
the doors and windows, and undoing a failed attempt (``snapshot`` / ``restore``)."""

from __future__ import annotations

import math

import numpy as np

from beliefscene.procedural.openings import (
    add_doors,
    add_windows,
    books_on_shelf,
    chance,
    clock,
    floor_plant,
    picture,
    uni,
)
from beliefscene.procedural.placement import (
    Canvas,
    Item,
    add_floor,
    facing_yaw,
    try_wall,
    walls_by,
)
from beliefscene.procedural.style import Style


def snapshot(c: Canvas) -> tuple[int, int, int, int]:
    """How many floor rectangles, items, wall items and keep-outs the room holds (for ``restore``)."""
    return len(c.floor), len(c.items), len(c.wall_items), len(c.keepout)


def restore(c: Canvas, snap: tuple[int, int, int, int]) -> None:
    """Remove what was added since ``snap = snapshot(c)`` (a failed attempt)."""
    del c.floor[snap[0] :], c.items[snap[1] :], c.wall_items[snap[2] :], c.keepout[snap[3] :]


def against_wall(
    c: Canvas, rng: np.random.Generator, label: str, w: float, d: float, h: float, rule: str = "longest"
) -> Item | None:
    """A piece of furniture against the first wall (by ``rule``) with room for it."""
    for wall in walls_by(c, rng, rule):
        r = try_wall(c, rng, wall, w, d, h, 0.1, 5)
        if r is not None:
            return add_floor(c, label, r, h, facing_yaw(wall))
    return None


def shelf_with_books(c: Canvas, rng: np.random.Generator, books: int = 2, depth: float | None = None) -> Item | None:
    """A shelf against a wall without windows, holding 1 to ``books`` rows of books (0: none)."""
    shelf = against_wall(
        c, rng, "shelf", uni(rng, 0.6, 1.4), depth or uni(rng, 0.28, 0.4), uni(rng, 1.2, 2.1), "no_window"
    )
    if shelf is not None and books:
        books_on_shelf(c, rng, shelf, int(rng.integers(1, books + 1)))
    return shelf


def wall_of(item: Item) -> int:
    """The wall an against-wall object stands on (from its yaw)."""
    return round(item.yaw / (math.pi / 2)) % 4


def decor(c: Canvas, rng: np.random.Generator, style: Style, scale: float = 1.0) -> None:
    """Plants by windows, pictures, a clock and curtains at the style's rates."""
    p = style.decor
    if chance(rng, p["plant"] * scale):
        floor_plant(c, rng)
    for _ in range(int(rng.integers(0, 3))):
        if chance(rng, p["picture"] * scale):
            picture(c, rng)
    if chance(rng, p["clock"] * scale * 0.5):
        clock(c, rng)


def doors_and_windows(c: Canvas, rng: np.random.Generator, style: Style, **window: float) -> None:
    """The room's doors, then its windows (``window``: sill, width, height or per_wall of ``add_windows``)."""
    add_doors(c)
    add_windows(c, rng, style, **window)  # type: ignore[arg-type]
