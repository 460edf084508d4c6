"""Fixtures of the navigation tests: a tiny hand-written building and the real data beside the checkout
(tests using it skip cleanly when it is absent)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path

import pytest

from beliefscene.core.scene import Bounds, Room, SceneGraph
from beliefscene.io.gibson import load_gibson

SHARED_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def box(x0: float, y0: float, x1: float, y1: float, z0: float = 0.0) -> Bounds:
    return Bounds((x0, y0, z0), (x1, y1, z0 + 2.5))


@pytest.fixture
def tiny() -> SceneGraph:
    """Three rooms in a row (r1 | r2 | r3, 4 m x 4 m each), a staircase r5 in r1's corner up to r4 above r1,
    and r6 far away. No edges and no path: the connectivity comes from elsewhere."""
    rooms = (
        Room("r1", box(0, 0, 4, 4), "bedroom"),
        Room("r2", box(4, 0, 8, 4), "hallway"),
        Room("r3", box(8, 0, 12, 4), "kitchen"),
        Room("r4", box(0, 0, 4, 4, z0=3.0), "bedroom", level=1),
        Room("r5", Bounds((0, 3, 0), (1, 4, 5.5)), "stairs"),
        Room("r6", box(20, 0, 22, 2), "closet"),
    )
    return SceneGraph("tiny", rooms, source="gibson")


def _data(folder: str) -> Path:
    path = SHARED_DATA / folder
    if not path.is_dir():
        pytest.skip(f"../shared/data/{folder} is not present")
    return path


@pytest.fixture
def gibson_data() -> Path:
    """``../shared/data/gibson3dsg``: the three Gibson buildings and their maps."""
    return _data("gibson3dsg")


@pytest.fixture(scope="session")
def gibson_scene() -> Callable[[str], SceneGraph]:
    """``gibson_scene("Allensville")``: a real Gibson building, loaded once per session (a second each)."""
    folder = _data("gibson3dsg")
    return functools.cache(lambda building: load_gibson(folder / f"3DSceneGraph_{building}.npz"))


@pytest.fixture
def mp3d_data() -> Path:
    """``../shared/data/mp3d``: the Matterport house 17DRP5sb8fy and its navigation graph."""
    return _data("mp3d")
