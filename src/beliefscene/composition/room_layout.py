"""Room layouts: the paper's per-cell class of one room's heatmaps, ``EMPTY`` where nothing is likely.

Heatmaps of one room are ``[C, S, S]`` values in [0, 1]; the grid convention is the one of
``beliefscene.core.heatmaps`` (row = y, col = x, origin (x_min, y_min)). ``docs/composition.md`` explains
the threshold.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

EMPTY = -1
"""Layout value of an "empty" cell."""

RELATIVE_THRESHOLD = 0.5
"""Default layout threshold, relative to the room's peak: a cell is empty when no class reaches half
of the largest value of the room's heatmaps (the map's own scale; see ``resolve_threshold``)."""

MIN_THRESHOLD = 0.05
"""Floor of the default threshold: a room whose heatmaps never reach 0.1 (peak) shows nothing."""

Layout = NDArray[np.int64]
"""``[S, S]`` class index per cell, ``EMPTY`` (-1) where empty."""


def resolve_threshold(heatmaps: NDArray[np.floating], threshold: float | None = None) -> float:
    """The absolute threshold for one room's heatmaps ``[C, S, S]``.

    An explicit ``threshold`` is used as given. ``None`` means ``max(MIN_THRESHOLD, RELATIVE_THRESHOLD *
    peak)``: model outputs are occupancy probabilities whose scale varies with the room (a confident
    small room peaks near 1, a large uncertain one near 0.3), so a fixed number would empty some rooms
    and fill others; half the peak keeps each room's clear structure and drops its faint tails.
    """
    if threshold is not None:
        return float(threshold)
    peak = float(np.max(heatmaps)) if heatmaps.size else 0.0
    return max(MIN_THRESHOLD, RELATIVE_THRESHOLD * peak)


def argmax_layout(heatmaps: NDArray[np.floating]) -> Layout:
    """Per-cell ArgMax over classes, ``[C, S, S]`` -> ``[S, S]`` (ties: lowest class index)."""
    return np.asarray(np.argmax(heatmaps, axis=0), np.int64)


def layout(heatmaps: NDArray[np.floating], threshold: float | None = None) -> Layout:
    """The paper's room layout ``[S, S]``: ArgMax class per cell, ``EMPTY`` where the max < threshold.

    ``threshold`` is absolute; ``None`` is relative to the room's peak (``resolve_threshold``).
    """
    level = resolve_threshold(heatmaps, threshold)
    out = argmax_layout(heatmaps)
    out[np.max(heatmaps, axis=0) < level] = EMPTY
    return out
