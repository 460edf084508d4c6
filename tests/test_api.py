"""The Python API of ``beliefscene/__init__.py`` and the example script that drives it."""

from __future__ import annotations

import runpy
import subprocess
import sys
from pathlib import Path

import pytest

import beliefscene
from beliefscene.io.scene_json import load_scene as load_scene_json

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "src" / "beliefscene" / "resources" / "field_test.json"


def test_every_name_of_all_resolves_and_import_stays_light() -> None:
    assert set(beliefscene.__all__) == {"__version__", *beliefscene._API}
    for name in beliefscene.__all__:
        assert getattr(beliefscene, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        beliefscene.nonsense  # noqa: B018
    code = "import sys, beliefscene; print('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "False\n"


def test_load_complete_and_save_a_scene(tmp_path: Path) -> None:
    from beliefscene import complete_scene, load_run, load_scene, save_completion

    scene = load_scene(EXAMPLE)
    completion = complete_scene(scene, load_run(None))
    placed = [b for room in completion.completed.rooms for b in room.blind]
    assert len(placed) == 4 and all(b.position is not None and b.candidates for b in placed)
    out, npz = save_completion(completion, tmp_path / "done.json")
    assert npz.is_file() and len([b for r in load_scene_json(out).rooms for b in r.blind]) == 4
    spark_dsg = pytest.importorskip("spark_dsg")
    graph_file, _ = save_completion(completion, tmp_path / "done.sparkdsg")
    from beliefscene import predicted_nodes

    nodes = predicted_nodes(spark_dsg.DynamicSceneGraph.load(str(graph_file)))
    assert sorted(n["label"] for n in nodes) == sorted(b.label for b in placed)


def test_bad_file_is_a_beliefscene_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(beliefscene.BeliefSceneError, match=r"bad\.json \(line 1\): not valid JSON"):
        beliefscene.load_scene(bad)


def test_the_spark_dsg_example_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                    monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    spark_dsg = pytest.importorskip("spark_dsg")
    out = tmp_path / "completed.sparkdsg"
    monkeypatch.setattr(sys, "argv", ["complete_dsg.py", "--out", str(out)])
    runpy.run_path(str(ROOT / "examples" / "complete_dsg.py"), run_name="__main__")
    text = capsys.readouterr().out
    assert "5 nodes in" in text and " in room R0 at " in text
    graph = spark_dsg.DynamicSceneGraph.load(str(out))
    assert any(node.attributes.is_predicted for node in graph.get_layer(spark_dsg.DsgLayers.OBJECTS).nodes)
