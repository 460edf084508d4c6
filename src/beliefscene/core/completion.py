"""The result of completing a scene: the predicted maps and the completed Belief Scene Graph.

``Maps`` is the one (occupancy, search) pair of the package: ``[rooms, C, S, S]`` arrays in the
scene's room order, ``occupancy`` the expected occupancy per cell and ``search`` (when the model has
a search head) each class map's search distribution, summing to 1; ``presence`` ``[rooms, C]`` is
P(at least one unseen instance of the class is in the room) (``ontology.presence.room_presence``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.scene import SceneGraph


@dataclass(frozen=True)
class Maps:
    """The predicted maps of a scene, ``[rooms, C, S, S]`` in the scene's room order, and their classes."""

    classes: tuple[str, ...]
    occupancy: NDArray[np.floating]
    search: NDArray[np.floating] | None = None
    presence: NDArray[np.floating] | None = None


@dataclass(frozen=True)
class Completion:
    """The result of ``complete_scene``: the scene given to the model (labels mapped, proposals added), the
    completed BSG, the predicted occupancy and search maps ``[rooms, C, S, S]``, one line per label
    mapped by meaning (``labels``) and the rooms' presence probabilities ``[rooms, C]`` (see ``Maps``)."""

    input: SceneGraph
    completed: SceneGraph
    heatmaps: NDArray[np.float32]
    classes: tuple[str, ...]
    proposed: int
    search: NDArray[np.float32] | None = None
    labels: tuple[str, ...] = ()
    presence: NDArray[np.float32] | None = None

    @property
    def maps(self) -> Maps:
        """The predicted maps as one ``Maps``."""
        return Maps(self.classes, self.heatmaps, self.search, self.presence)
