"""What every source of Omega is (the ``Provider`` protocol) and the calibrations of its raw scores.

``pmi_calibration`` maps raw ``[rooms, classes]`` scores to [0, 1]; ``double_centred_z`` and
``standard_z`` put them on one scale for the weighted ensemble (``ontology.ensemble``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

PMI_SLOPE = 1.0
PMI_OFFSET = -1.5
"""Calibration constants of ``pmi_calibration`` (see there for how they were chosen)."""


@runtime_checkable
class Provider(Protocol):
    """One source of Omega. ``prompt`` is the template recorded in the provenance."""

    name: str
    model: str
    prompt: str

    def query_text(self, room: str, classes: Sequence[str]) -> str:
        """The exact text of one room's query (the cache key)."""
        ...

    def score(self, room: str, classes: Sequence[str]) -> list[float]:
        """Raw scores of every class for one room type."""
        ...

    def calibrate(self, raw: np.ndarray) -> np.ndarray:
        """``[rooms, classes]`` raw scores -> Omega values in [0, 1]."""
        ...

    def zscore(self, raw: np.ndarray) -> np.ndarray:
        """``[rooms, classes]`` raw scores -> standardised scores for the weighted ensemble (NaN: unknown)."""
        ...


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return np.asarray(1.0 / (1.0 + np.exp(-x)))


def pmi_calibration(raw: np.ndarray, slope: float = PMI_SLOPE, offset: float = PMI_OFFSET) -> np.ndarray:
    """``sigmoid(slope * z + offset)`` of the class-centred, globally standardised raw scores.

    Subtracting each class's mean over the room types turns log P(object | room) into a pointwise
    mutual information (it removes how common or long the object's name is) and a cosine
    similarity into "more typical of this room than of others". Dividing by the standard
    deviation of the whole matrix makes the scale model-independent. The offset puts a class
    that is average for a room below 0.5: most classes are absent from most room types.
    """
    raw = np.asarray(raw, dtype=np.float64)
    centred = raw - raw.mean(axis=0, keepdims=True)
    spread = float(centred.std())
    z = centred / spread if spread > 0 else centred
    return _sigmoid(slope * z + offset)


def double_centred_z(raw: np.ndarray) -> np.ndarray:
    """Raw scores minus their class (column) mean and room (row) mean, divided by the spread.

    For log-likelihoods this is a pointwise mutual information against both priors: the class
    mean removes how common or long an object's name is, the room mean removes how much a room's
    prompt favours any continuation. Used by the weighted ensemble (``ensemble.Blend``).
    """
    raw = np.asarray(raw, dtype=np.float64)
    centred = raw - raw.mean(axis=0, keepdims=True) - raw.mean(axis=1, keepdims=True) + raw.mean()
    spread = float(centred.std())
    return centred / spread if spread > 0 else centred


def standard_z(values: np.ndarray) -> np.ndarray:
    """Values standardised over their finite cells (NaN, a cell the source does not know, stays NaN)."""
    values = np.asarray(values, dtype=np.float64)
    known = np.isfinite(values)
    if not known.any():
        return values
    spread = float(values[known].std())
    centred = values - values[known].mean()
    return centred / spread if spread > 0 else centred
