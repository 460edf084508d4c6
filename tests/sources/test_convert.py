"""``load_any`` / ``iter_source`` dispatch and ``beliefscene convert`` through the CLI entry point."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import pytest

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.io.registry import iter_source, load_any, source_files
from beliefscene.io.scene_json import load_scene, save_scene, scene_schema

TINY = Path(__file__).resolve().parents[1] / "fixtures" / "tiny.house"


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeliefSceneWarning)
        yield


def test_load_any_dispatches_on_suffix(tmp_path: Path):
    scene = load_any(TINY)
    assert scene.source == "mp3d"
    save_scene(scene, tmp_path / "tiny.json")
    again = load_any(tmp_path / "tiny.json")
    assert again.source == "mp3d" and again.edges == scene.edges
    assert [(o.id, o.label, o.size) for r in again.rooms for o in r.objects] == [
        (o.id, o.label, o.size) for r in scene.rooms for o in r.objects
    ]
    with pytest.raises(BeliefSceneError, match=r"tiny\.txt: unknown input type '\.txt'"):
        load_any(tmp_path / "tiny.txt")


def test_iter_source_expands_folders_and_names_missing_paths(tmp_path: Path):
    (tmp_path / "a").mkdir()
    shutil.copy(TINY, tmp_path / "a" / "one.house")
    shutil.copy(TINY, tmp_path / "a" / "two.house")
    (tmp_path / "a" / "readme.txt").write_text("not a house")
    assert [p.name for p in source_files("mp3d", [str(tmp_path / "a")])] == ["one.house", "two.house"]
    scenes = list(iter_source("mp3d", [str(tmp_path / "a"), str(TINY)], Issues()))
    assert len(scenes) == 3
    with pytest.raises(BeliefSceneError, match=r"nowhere\.house: no such file or folder"):
        list(iter_source("mp3d", [str(tmp_path / "nowhere.house")], Issues()))
    with pytest.raises(BeliefSceneError, match=r"a: folder has no \.npz files"):
        list(iter_source("gibson", [str(tmp_path / "a")], Issues()))
    with pytest.raises(BeliefSceneError, match="unknown source kind 'hm3d'"):
        list(iter_source("hm3d", [str(TINY)], Issues()))


def test_iter_source_skips_an_unreadable_file_unless_strict(tmp_path: Path):
    bad = tmp_path / "bad.house"
    bad.write_text("garbage\n")
    issues = Issues()
    scenes = list(iter_source("mp3d", [str(bad), str(TINY)], issues))
    assert [s.id for s in scenes] == ["tiny"] and issues.counts["unreadable file"] == 1
    assert "bad.house (line 1): not a Matterport3D" in issues.examples["unreadable file"]
    with pytest.raises(BeliefSceneError, match=r"bad\.house"):
        list(iter_source("mp3d", [str(bad), str(TINY)], Issues(strict=True)))


def test_cli_convert_writes_valid_scene_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    out = tmp_path / "out" / "tiny.json"
    assert main(["convert", str(TINY), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "tiny (mp3d): 3 rooms" in printed and "objects: 6, 4 (67%) mapped" in printed
    assert "bottle (1)" in printed and f"wrote {out}" in printed
    import jsonschema

    data = json.loads(out.read_text())
    jsonschema.validate(data, scene_schema())
    scene = load_scene(out)
    assert [r.type for r in scene.rooms] == ["bedroom", "kitchen", "bathroom"]
    assert scene.edges == (("r0", "r1"), ("r0", "r2"))


def test_cli_convert_strict_fails_on_skipped_object(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    assert main(["convert", str(TINY), "--out", str(tmp_path / "x.json"), "--strict"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "object 6" in err[0]
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize(
    ("name", "content"), [("broken.house", "nope\n"), ("broken.npz", "nope\n"), ("broken.json", "{")]
)
def test_cli_prints_one_error_line_for_a_broken_file(tmp_path: Path, capsys: pytest.CaptureFixture[str], name, content):
    path = tmp_path / name
    path.write_text(content)
    assert main(["convert", str(path), "--out", str(tmp_path / "out.json")]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}") and "Traceback" not in captured.err
    assert not (tmp_path / "out.json").exists()


def test_cli_convert_real_files(shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    out = tmp_path / "house.json"
    assert main(["convert", str(shared_data / "mp3d" / "17DRP5sb8fy.house"), "--out", str(out)]) == 0
    assert "17DRP5sb8fy (mp3d): 10 rooms" in capsys.readouterr().out
    assert load_scene(out).num_objects == 186
