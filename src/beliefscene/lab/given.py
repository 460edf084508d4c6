"""The 20 given real buildings of the building search's calibration and hedging (``navigation.room_calibration``,
``navigation.hedging``): the four validation buildings (``lab.real``) and the 16 door-less Gibson homes of
``gibson3dsg-buildings/``, read as ``evaluate-search`` reads them; and the procedural seed the maps are fitted on.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from beliefscene.core.errors import Issues
from beliefscene.core.scene import SceneGraph
from beliefscene.io.registry import load_any
from beliefscene.lab.common import default_data_dir
from beliefscene.lab.real import validation_buildings
from beliefscene.ontology.resolve import resolve_labels

PROCEDURAL_SEED = 7
"""Master seed of the procedural buildings the room calibration is fitted on (domain-randomised as the
training data; not the training dataset's seed 1)."""


def given_buildings(data: Path | None = None) -> list[Path]:
    """The given buildings' scene files that are present under ``data`` (default ``default_data_dir()``)."""
    folder = data if data is not None else default_data_dir()
    four = [p for p in validation_buildings(folder).values() if p.is_file()]
    return four + sorted((folder / "gibson3dsg-buildings").glob("gibson-*.json"))


def load_given(path: Path) -> SceneGraph:
    """A given building as ``evaluate-search`` reads it (labels resolved), the loaders' warnings hushed."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return resolve_labels(load_any(path, Issues()), source=path)[0]
