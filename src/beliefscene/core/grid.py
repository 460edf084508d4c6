"""The heatmap grid's one contract: its default, its bounds, and the (grid, classes) match of maps.

Each room gets an S x S grid over its axis-aligned XY bounds; cell ``[row, col]``: row follows y, col
follows x, origin at (x_min, y_min). Maps are ``[rooms, C, S, S]``; two sets of maps (a dataset and a
run, a run and a heatmap file) fit together when their (S, class names) are equal.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from beliefscene.core.errors import BeliefSceneError

DEFAULT_GRID = 16
"""Cells per side (S) unless told otherwise: the paper's grid."""
MIN_GRID = 2
MAX_GRID = 1024
"""Accepted cells per side: ``MIN_GRID`` to ``MAX_GRID``; a blind ``cell`` index lies in ``[0, MAX_GRID)``."""


def grid_problem(value: object) -> str | None:
    """Why ``value`` is not a valid grid (cells per side), or None when it is."""
    if not isinstance(value, int) or isinstance(value, bool):
        return f"is {value!r}, not a whole number"
    if not MIN_GRID <= value <= MAX_GRID:
        return f"is {value}, not between {MIN_GRID} and {MAX_GRID}"
    return None


def check_same_grid(
    first: tuple[int, Sequence[str]],
    second: tuple[int, Sequence[str]],
    names: tuple[str, str] = ("dataset", "run"),
    path: str | Path | None = None,
    hint: str = "",
) -> None:
    """One ``BeliefSceneError`` unless two (grid, class names) pairs agree; ``names`` say whose they are,
    ``hint`` is added to the message."""
    (grid_a, classes_a), (grid_b, classes_b) = first, second
    if grid_a != grid_b or tuple(classes_a) != tuple(classes_b):
        raise BeliefSceneError(
            f"{names[0]} grid/classes ({grid_a}, {len(classes_a)}) do not match the {names[1]}'s "
            f"({grid_b}, {len(classes_b)})" + (f": {hint}" if hint else ""),
            path,
        )
