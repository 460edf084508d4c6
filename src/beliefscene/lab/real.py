"""The four real validation buildings the experiments measure on (never fitted on), read from the real data folder.

Gibson 3D Scene Graph Allensville, Benevolence, Collierville and the Matterport3D house 17DRP5sb8fy;
they are not shipped (their terms forbid it): ``lab.common.default_data_dir`` says where they are looked for.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from beliefscene.core.errors import Issues
from beliefscene.core.scene import SceneGraph
from beliefscene.io.gibson import load_gibson
from beliefscene.io.mp3d import load_house
from beliefscene.lab.common import default_data_dir

VALIDATION_BUILDINGS = {
    "Allensville": "gibson3dsg/3DSceneGraph_Allensville.npz",
    "Benevolence": "gibson3dsg/3DSceneGraph_Benevolence.npz",
    "Collierville": "gibson3dsg/3DSceneGraph_Collierville.npz",
    "Matterport": "mp3d/17DRP5sb8fy.house",
}
"""Building name -> its file in the real data folder."""


def validation_buildings(data: Path | None = None) -> dict[str, Path]:
    """Name -> path of each validation building under ``data`` (default ``default_data_dir()``)."""
    folder = data if data is not None else default_data_dir()
    return {name: folder / relative for name, relative in VALIDATION_BUILDINGS.items()}


def load_building(path: Path) -> SceneGraph:
    """A validation building as a scene graph (a ``.house`` or a Gibson ``.npz``), the loaders' warnings hushed."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_house(path, Issues()) if path.suffix == ".house" else load_gibson(path, Issues())
