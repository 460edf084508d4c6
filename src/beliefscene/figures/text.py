"""Readable text on the figures: labels that do not pile up, and an outline that keeps them legible.

Text sizes are estimated from the font size and the number of characters (``text_size``), never measured:
measuring a text's extent makes matplotlib lay the figure out, which cost more than drawing it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from matplotlib import patheffects

OUTLINE = [patheffects.withStroke(linewidth=2.0, foreground="white")]
"""A white halo around text drawn over coloured boxes."""
_NARROW = frozenset("fijlrtIJ .,:;'!|()[]-/")
_WIDE = frozenset("mwMW@%<=>+~#&")
_EM: dict[bool, tuple[float, float, float, float, float]] = {False: (0.4, 0.65, 0.8, 1.0, 0.1),
                                                              True: (0.5, 0.73, 0.86, 1.1, 0.1)}  # fmt: skip
"""Upper bounds of DejaVu Sans' (matplotlib's default font) character widths in em, regular and bold: narrow,
other lower-case letters and digits, other capitals, wide (and any other character); then the two ends' slack."""
LINE_EM = 1.2
"""Height of one line of text in em (the glyphs span 1.04 em); each further line adds NEXT_LINE_EM (1.46)."""
NEXT_LINE_EM = 1.5

Box = tuple[float, float, float, float]
"""An axis-aligned box ``(x0, y0, x1, y1)``, in inches on the figure unless told."""


def _line_em(line: str, bold: bool) -> float:
    narrow, other, capital, wide, ends = _EM[bold]
    total = ends
    for ch in line:
        if ch in _NARROW:
            total += narrow
        elif ch in _WIDE or not ch.isascii():
            total += wide
        elif ch.isupper():
            total += capital
        else:
            total += other
    return total


def text_size(text: str, fontsize: float, bold: bool = False) -> tuple[float, float]:
    """Width and height in inches of ``text`` (lines split on newlines) at ``fontsize`` points: an upper
    estimate from its characters (at most about a quarter too wide for words), without drawing it."""
    lines = text.split("\n")
    em = fontsize / 72.0
    return max(_line_em(line, bold) for line in lines) * em, (LINE_EM + (len(lines) - 1) * NEXT_LINE_EM) * em


def overlaps(a: Box, b: Box) -> bool:
    """Whether two boxes share more than an edge."""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def inside(box: Box, bounds: Box) -> bool:
    """Whether ``box`` lies within ``bounds``."""
    return box[0] >= bounds[0] and box[1] >= bounds[1] and box[2] <= bounds[2] and box[3] <= bounds[3]


def first_free(candidates: Iterable[Box], taken: Sequence[Box], bounds: Box | None = None) -> Box | None:
    """The first candidate box inside ``bounds`` (when given) that overlaps none of ``taken``; None if none is."""
    for box in candidates:
        if (bounds is None or inside(box, bounds)) and not any(overlaps(box, t) for t in taken):
            return box
    return None


def square(x: float, y: float, half: float) -> Box:
    """The box of a marker at ``(x, y)`` that reaches ``half`` from it on every side."""
    return (x - half, y - half, x + half, y + half)


def beside(x: float, y: float, w: float, h: float, half: float, gap: float) -> list[Box]:
    """Candidate boxes of a ``w`` x ``h`` label beside a marker at ``(x, y)`` whose box reaches ``half`` from it,
    ``gap`` away from that box: right, left, above, below, the four diagonals; then the same one marker farther."""
    boxes: list[Box] = []
    for d in (half + gap, 3 * half + gap):
        e = max(half, 0.7 * d)  # the diagonals: clear of the marker's box
        boxes += [
            (x + d, y - h / 2, x + d + w, y + h / 2),
            (x - d - w, y - h / 2, x - d, y + h / 2),
            (x - w / 2, y + d, x + w / 2, y + d + h),
            (x - w / 2, y - d - h, x + w / 2, y - d),
            (x + e, y + e, x + e + w, y + e + h),
            (x - e - w, y + e, x - e, y + e + h),
            (x + e, y - e - h, x + e + w, y - e),
            (x - e - w, y - e - h, x - e, y - e),
        ]
    return boxes


def move_inside(box: Box, bounds: Box) -> Box:
    """``box`` shifted the least to lie within ``bounds`` (left and bottom aligned when it is larger)."""
    dx = max(bounds[0] - box[0], min(0.0, bounds[2] - box[2]))
    dy = max(bounds[1] - box[1], min(0.0, bounds[3] - box[3]))
    return (box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy)
