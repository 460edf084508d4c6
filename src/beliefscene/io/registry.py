"""Sources of scene graphs: real data (Matterport3D ``.house``, Stanford 3DSG ``.npz``, scene JSON)
and the procedural generator (``beliefscene.procedural``). Every source returns validated SceneGraphs.

``load_any`` picks the loader by the file's kind (``io.kinds``); ``iter_source`` walks files and
folders for one kind (used by ``beliefscene generate``).
"""

from __future__ import annotations

import importlib
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.labels import CLASSES, map_label
from beliefscene.core.scene import SceneGraph
from beliefscene.io.kinds import SUFFIXES, kind_of


@dataclass(frozen=True)
class Source:
    """A kind of scene-graph file: its suffix, its loader ``"module:function"`` (a function
    ``(path, issues) -> SceneGraph``, imported on first use) and a line for ``--help``."""

    suffix: str
    loader: str
    description: str


SOURCES: dict[str, Source] = {
    "mp3d": Source(SUFFIXES["mp3d"], "beliefscene.io.mp3d:load_house", "Matterport3D .house files"),
    "gibson": Source(SUFFIXES["gibson"], "beliefscene.io.gibson:load_gibson", "Stanford 3D Scene Graph .npz files"),
    "scenes": Source(
        SUFFIXES["scenes"], "beliefscene.io.scene_json:load_scene", "scene JSON files (beliefscene.scene/1)"
    ),
    "dsg": Source(SUFFIXES["dsg"], "beliefscene.io.dsg:load_dsg", "Hydra / spark_dsg scene graphs (.sparkdsg)"),
}
"""The registry of real-data kinds (``generate KIND FILES...``, ``load_any``). A Spark-DSG graph saved as
``.json`` is recognised by its header (``io.kinds.kind_of``)."""


def _loader(kind: str) -> Callable[[Path, Issues], SceneGraph]:
    source = SOURCES.get(kind)
    if source is None:
        raise BeliefSceneError(f"unknown source kind {kind!r} (expected one of {', '.join(SOURCES)})")
    module, function = source.loader.split(":")
    loader: Callable[[Path, Issues], SceneGraph] = getattr(importlib.import_module(module), function)
    return loader


def load_any(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Load one file of any supported kind, chosen by its suffix."""
    issues = issues if issues is not None else Issues()
    if Path(path).is_dir():
        raise BeliefSceneError("is a folder; convert reads one file (generate takes folders)", path)
    return _loader(kind_of(path))(Path(path), issues)


def source_files(kind: str, inputs: list[str]) -> list[Path]:
    """The files of ``kind`` named by ``inputs``: files as given, folders expanded (recursively, sorted)."""
    suffix = SUFFIXES.get(kind)
    if suffix is None:
        raise BeliefSceneError(f"unknown source kind {kind!r} (expected one of {', '.join(SOURCES)})")
    files: list[Path] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            found = sorted(p for p in path.rglob(f"*{suffix}") if p.is_file())
            if not found:
                raise BeliefSceneError(f"folder has no {suffix} files", path)
            files.extend(found)
        elif path.is_file():
            files.append(path)
        else:
            raise BeliefSceneError("no such file or folder", path)
    return files


def iter_source(kind: str, inputs: list[str], issues: Issues) -> Iterator[SceneGraph]:
    """Load every ``kind`` file of ``inputs`` in order; a file that fails to load is skipped with a warning
    (raised when ``issues.strict``). Missing paths and unknown kinds raise before anything is loaded."""
    load = _loader(kind)
    for path in source_files(kind, inputs):
        try:
            yield load(path, issues)
        except BeliefSceneError as error:
            if issues.strict:
                raise
            issues.report("unreadable file", str(error))


def describe(scene: SceneGraph) -> list[str]:
    """A short human summary of a scene: rooms and their types, objects, share mapped to the classes."""
    types = Counter(room.type or "untyped" for room in scene.rooms)
    labels = [obj.label for room in scene.rooms for obj in room.objects]
    mapped = sum(1 for label in labels if map_label(label) is not None)
    share = mapped / len(labels) if labels else 0.0
    classes = len({map_label(label) for label in labels} - {None})
    return [
        f"{scene.id} ({scene.source}): {len(scene.rooms)} rooms, {len(scene.edges)} adjacency edges",
        "room types: " + ", ".join(f"{name} {n}" for name, n in types.most_common()),
        f"objects: {len(labels)}, {mapped} ({share:.0%}) mapped to {classes} of the {len(CLASSES)} classes",
    ]
