"""The one rule that decides a scene file's kind, for reading and for writing.

Kinds: ``mp3d`` (Matterport3D ``.house``), ``gibson`` (Stanford 3D Scene Graph ``.npz``), ``scenes``
(scene JSON, ``beliefscene.scene/1``) and ``dsg`` (Spark-DSG: ``.sparkdsg``, or ``.json`` whose first
key is Spark-DSG's header).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from beliefscene.core.errors import BeliefSceneError

DSG_SUFFIX = ".sparkdsg"
SUFFIXES: dict[str, str] = {"mp3d": ".house", "gibson": ".npz", "scenes": ".json", "dsg": DSG_SUFFIX}
"""File suffix of each kind."""
DSG_HEADER = "SPARK_DSG_header"
"""First key of a Spark-DSG JSON file; tells it apart from scene JSON."""


def is_dsg_json(path: str | Path) -> bool:
    """Whether a ``.json`` file is a Spark-DSG graph (its header comes first) rather than scene JSON."""
    try:  # only a regular file is opened: a FIFO would block the open, a device never end
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False
        with Path(path).open("rb") as handle:
            return DSG_HEADER.encode() in handle.read(4096)
    except OSError:
        return False


def kind_of(path: str | Path) -> str:
    """The kind of an input file by its suffix (``.house`` -> mp3d, ``.npz`` -> gibson, ``.json`` -> scenes
    or dsg by its header, ``.sparkdsg`` -> dsg)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".json":
        return "dsg" if is_dsg_json(path) else "scenes"
    for kind, expected in SUFFIXES.items():
        if suffix == expected:
            return kind
    known = ", ".join(SUFFIXES.values())
    raise BeliefSceneError(f"unknown input type {suffix or '(no suffix)'!r}; expected one of {known}", path)


def is_dsg_file(path: str | Path) -> bool:
    """Whether an input file is a Spark-DSG graph: ``.sparkdsg``, or ``.json`` with Spark-DSG's header."""
    suffix = Path(path).suffix.lower()
    return suffix == DSG_SUFFIX or (suffix == ".json" and is_dsg_json(path))


def writes_dsg(out: str | Path, scene_path: str | Path | None = None) -> bool:
    """Whether a completion written to ``out`` is a Spark-DSG graph: ``.sparkdsg`` always, ``.json`` when
    the input is a Spark-DSG JSON file (else scene JSON)."""
    suffix = Path(out).suffix.lower()
    from_dsg_json = scene_path is not None and Path(scene_path).suffix.lower() == ".json" and is_dsg_file(scene_path)
    return suffix == DSG_SUFFIX or (suffix == ".json" and from_dsg_json)
