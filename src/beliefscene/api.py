"""The few functions of the Python API that are not one stage's own (``beliefscene.__all__``)."""

from __future__ import annotations

from pathlib import Path

from beliefscene.errors import Issues
from beliefscene.predict import Completion, write_completion
from beliefscene.scene import SceneGraph


def load_scene(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Read a scene graph from any supported file: scene JSON, Matterport3D ``.house``, Stanford 3D
    Scene Graph ``.npz``, Spark-DSG ``.sparkdsg`` or JSON (chosen by suffix and header). Bad input is
    one ``BeliefSceneError`` naming the file; skipped problems are warnings, counted in ``issues``."""
    from beliefscene.sources import load_any

    return load_any(path, issues)


def save_completion(completion: Completion, out: str | Path) -> tuple[Path, Path]:
    """Write a completion as ``predict --out`` does: ``OUT.json`` (scene JSON) or ``OUT.sparkdsg`` (a
    spark_dsg graph of the input scene with the predicted objects), and ``OUT.heatmaps.npz`` beside it."""
    from beliefscene.dsg_write import DSG_SUFFIX, write_dsg_completion

    if Path(out).suffix.lower() == DSG_SUFFIX:
        return write_dsg_completion(completion, out)
    return write_completion(completion, out)
