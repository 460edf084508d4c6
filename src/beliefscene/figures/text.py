"""Readable text on the figures: labels that do not pile up, and an outline that keeps them legible."""

from __future__ import annotations

import math
from collections.abc import Sequence

from matplotlib import patheffects

OUTLINE = [patheffects.withStroke(linewidth=2.0, foreground="white")]
"""A white halo around text drawn over coloured boxes."""


def spaced(points: Sequence[tuple[float, float]], min_gap: float) -> list[int]:
    """The indices of ``points`` (metres) to label, in order: each at least ``min_gap`` metres from every one
    labelled before it (the others would pile up on it)."""
    kept: list[int] = []
    for i, (x, y) in enumerate(points):
        if all(math.hypot(x - points[j][0], y - points[j][1]) >= min_gap for j in kept):
            kept.append(i)
    return kept
