"""What the ``lab`` commands share: their argument parser, where the shipped resources and the real data lie."""

from __future__ import annotations

import argparse
import os
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

from beliefscene.core.errors import BeliefSceneError

DATA_VARIABLE = "BELIEFSCENE_DATA"
"""Environment variable naming the folder of real reference data (``hm3d-rooms/``, ``mp3d/``, ...)."""


class LabParser(argparse.ArgumentParser):
    """An argument parser for ``beliefscene lab NAME``: its errors are ``BeliefSceneError`` (one line, exit 2)."""

    def __init__(self, name: str, doc: str | None, **kwargs: Any) -> None:
        super().__init__(
            prog=f"beliefscene lab {name}",
            description=doc,
            formatter_class=argparse.RawDescriptionHelpFormatter,
            **kwargs,
        )

    def error(self, message: str) -> NoReturn:
        raise BeliefSceneError(f"{self.prog}: {message} (see --help)")


def resource_path(name: str) -> Path:
    """The path of the shipped resource ``name`` (``"room_frequencies.json"``, ``"procthor/placement.tsv"``)."""
    return Path(str(resources.files("beliefscene").joinpath("resources", *name.split("/"))))


def default_data_dir() -> Path:
    """The folder of real reference data: ``$BELIEFSCENE_DATA``, else ``../shared/data`` from the working
    directory (beside a checkout of the project, where it lies for its tests)."""
    return Path(os.environ.get(DATA_VARIABLE) or Path("..") / "shared" / "data")
