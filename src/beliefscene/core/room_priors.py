"""What a room's type is likely to be before looking at its objects: how common each type is in
homes, and how large and how elongated rooms of each type are.

Used by the room-type posterior of blind-node proposals (``composition.room_type_posterior``) when a
plain scene graph gives no room type. The home figures are rounded from
``beliefscene lab derive-room-stats`` on the 50 HM3D-Semantics homes of
``../shared/data/hm3d-rooms`` (712 rooms; HM3D's "utility room" is split evenly between our
``laundry_room`` and ``utility_room``, its "outdoor area" between ``porch`` and ``balcony``), the
same source as the procedural generator's ``sources.procedural.stats``. Areas are of the room's
axis-aligned box in m^2; the aspect ratio is its long side over its short side.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.scene import Bounds


@dataclass(frozen=True)
class RoomTypePrior:
    """``per_home``: mean rooms of the type per home; ``area``: p10, p50, p90 (m^2); ``aspect``: p50, p90."""

    per_home: float
    area: tuple[float, float, float]
    aspect: tuple[float, float]


_BROAD = RoomTypePrior(0.1, (6.0, 20.0, 60.0), (1.3, 2.2))
"""Types HM3D homes do not label (tv rooms, gyms, classrooms, ...): rarer than any home type, any size."""

ROOM_TYPE_PRIORS: dict[str, RoomTypePrior] = {
    "bedroom": RoomTypePrior(3.0, (9.8, 15.8, 26.8), (1.2, 1.6)),
    "hallway": RoomTypePrior(2.42, (2.0, 9.3, 26.6), (1.6, 3.4)),
    "bathroom": RoomTypePrior(2.18, (3.0, 5.5, 11.7), (1.3, 2.0)),
    "living_room": RoomTypePrior(1.22, (13.0, 23.7, 48.6), (1.3, 1.8)),
    "kitchen": RoomTypePrior(1.12, (10.4, 15.8, 30.0), (1.3, 1.8)),
    "toilet": RoomTypePrior(0.92, (1.2, 2.1, 3.8), (1.3, 2.2)),
    "closet": RoomTypePrior(0.74, (1.6, 3.8, 12.9), (1.6, 3.1)),
    "office": RoomTypePrior(0.56, (9.7, 12.8, 37.5), (1.2, 1.9)),
    "entryway": RoomTypePrior(0.5, (4.0, 7.0, 12.0), (1.3, 2.0)),  # HM3D has none: MP3D and published foyers
    "dining_room": RoomTypePrior(0.40, (9.7, 15.3, 22.0), (1.2, 2.0)),
    "laundry_room": RoomTypePrior(0.23, (3.4, 6.3, 13.5), (1.6, 2.0)),
    "utility_room": RoomTypePrior(0.23, (3.4, 6.3, 13.5), (1.6, 2.0)),
    "porch": RoomTypePrior(0.28, (6.7, 14.4, 74.4), (2.0, 3.7)),
    "balcony": RoomTypePrior(0.28, (6.7, 14.4, 74.4), (2.0, 3.7)),
    "garage": RoomTypePrior(0.26, (16.3, 24.4, 67.4), (1.2, 2.3)),
    "family_room": RoomTypePrior(0.1, (13.0, 23.7, 48.6), (1.3, 1.8)),  # living-room variants of MP3D
    "tv_room": RoomTypePrior(0.1, (13.0, 23.7, 48.6), (1.3, 1.8)),
    "lounge": RoomTypePrior(0.1, (14.0, 22.0, 40.0), (1.3, 2.2)),  # published planning guidance
    "meeting_room": RoomTypePrior(0.1, (14.0, 20.0, 32.0), (1.3, 2.2)),
    "classroom": RoomTypePrior(0.1, (48.0, 58.0, 70.0), (1.3, 2.2)),
    "library": RoomTypePrior(0.1, (60.0, 90.0, 140.0), (1.3, 2.2)),
}
"""Per room type: how common (HM3D homes) and how large and elongated; other types get ``_BROAD``."""

_Z90 = 1.2816
"""The standard normal's 90th percentile: a log-normal's sigma from its p50 and p90."""


def room_type_prior(room_types: Sequence[str]) -> NDArray[np.float64]:
    """P(room type) ``[R]``: proportional to the mean count per home."""
    weights = np.array([ROOM_TYPE_PRIORS.get(t, _BROAD).per_home for t in room_types], np.float64)
    return weights / weights.sum()


def geometry_log_likelihood(bounds: Bounds, room_types: Sequence[str]) -> NDArray[np.float64]:
    """log p(area, aspect | room type) ``[R]`` (up to a shared constant) of a room's box.

    Area and aspect ratio are log-normal per type (through the p10/p50/p90 and p50/p90 of
    ``ROOM_TYPE_PRIORS``). A degenerate box (under 0.25 m^2, or a side under 0.1 m) is clamped there.
    """
    dx, dy = abs(bounds.size[0]), abs(bounds.size[1])
    long, short = max(dx, dy, 0.1), max(min(dx, dy), 0.1)
    log_area, log_aspect = math.log(max(long * short, 0.25)), math.log(long / short)
    area_median, sigma_area, aspect_median, sigma_aspect = _log_normals(tuple(room_types))
    return np.asarray(
        -0.5 * ((log_area - area_median) / sigma_area) ** 2
        - np.log(sigma_area)
        - 0.5 * ((log_aspect - aspect_median) / sigma_aspect) ** 2
        - np.log(sigma_aspect),
        np.float64,
    )


@lru_cache(maxsize=8)
def _log_normals(room_types: tuple[str, ...]) -> tuple[NDArray[np.float64], ...]:
    """Per type ``[R]`` each: log median area, its sigma, log median aspect ratio, its sigma (at least 0.1)."""
    priors = [ROOM_TYPE_PRIORS.get(t, _BROAD) for t in room_types]
    area_median = np.array([math.log(p.area[1]) for p in priors])
    sigma_area = np.array([(math.log(p.area[2]) - math.log(p.area[0])) / (2 * _Z90) for p in priors])
    aspect_median = np.array([math.log(p.aspect[0]) for p in priors])
    sigma_aspect = np.array([max(math.log(p.aspect[1] / p.aspect[0]) / _Z90, 0.1) for p in priors])
    for values in (area_median, sigma_area, aspect_median, sigma_aspect):
        values.flags.writeable = False  # cached: shared by every caller
    return area_median, sigma_area, aspect_median, sigma_aspect
