"""Bad input: each case gives one clear message naming the file and the line, room or object."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path
from typing import Any

import pytest

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.io.mp3d import load_house
from beliefscene.io.scene_json import load_scene

TINY = Path(__file__).resolve().parents[1] / "fixtures" / "tiny.house"


def _house_with(tmp_path: Path, old: str, new: str) -> Path:
    """A copy of the tiny house with one line changed."""
    text = TINY.read_text()
    assert old in text
    path = tmp_path / "broken.house"
    path.write_text(text.replace(old, new, 1))
    return path


def _line_of(path: Path, start: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if line.startswith(start))


def _scene(rooms: list[dict[str, Any]]) -> dict[str, Any]:
    return {"format": "beliefscene.scene/1", "building": {"id": "b", "source": "test"}, "rooms": rooms}


def _room(**extra: Any) -> dict[str, Any]:
    room: dict[str, Any] = {"id": "r0", "bounds": {"min": [0, 0, 0], "max": [4, 3, 2.5]}, "objects": []}
    room.update(extra)
    return room


def _write(tmp_path: Path, data: Any, name: str = "scene.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("old", "new", "problem"),
    [
        ("O  4 2 4  1.5 5 0.4  1 0 0", "O  4 2 4  1.5 5  1 0 0", "O line has 23 fields, expected 24"),
        ("O  4 2 4  1.5 5 0.4", "O  4 2 4  1.5 five 0.4", "could not convert string to float: 'five'"),
        ("O  4 2 4  1.5 5 0.4", "O  4 2 4  1.5 nan 0.4", "NaN or infinite value"),
        ("R  2 0  0 0  a  1.5 5.1 0  0 4.2 0", "R  2 0  0 0  a  1.5 5.1 0  0 4.2 zero", "could not convert"),
    ],
)
def test_malformed_house_line_is_skipped_with_file_and_line(tmp_path: Path, old: str, new: str, problem: str):
    path = _house_with(tmp_path, old, new)
    line = _line_of(path, new[:8])
    issues = Issues()
    with pytest.warns(BeliefSceneWarning) as caught:
        load_house(path, issues)
    malformed = [str(w.message) for w in caught if "line has" in str(w.message) or "line:" in str(w.message)]
    assert len(malformed) == 1
    assert malformed[0].startswith(f"{path} (line {line}): ") and problem in malformed[0]
    assert issues.counts["malformed line"] == 1


def test_malformed_house_line_raises_when_strict(tmp_path: Path):
    path = _house_with(tmp_path, "C  4  5 sofa#set  10 sofa", "C  4  5 sofa#set  ten sofa")
    line = _line_of(path, "C  4")
    with pytest.raises(BeliefSceneError, match=rf"broken\.house \(line {line}\): C line: invalid literal"):
        load_house(path, Issues(strict=True))


def test_object_of_a_malformed_category_line_is_reported(tmp_path: Path):
    path = _house_with(tmp_path, "C  4  5 sofa#set  10 sofa", "C  4  5 sofa#set")
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match="object refers to category 4, which the file lacks"):
        scene = load_house(path, issues)
    assert "o4" not in {o.id for r in scene.rooms for o in r.objects}


def test_not_a_house_file(tmp_path: Path):
    path = tmp_path / "notes.house"
    path.write_text("just some notes\n")
    with pytest.raises(BeliefSceneError, match=r"notes\.house \(line 1\): not a Matterport3D \.house file"):
        load_house(path)


def test_house_without_regions_is_an_empty_building(tmp_path: Path):
    path = tmp_path / "empty.house"
    path.write_text("ASCII 1.1\nH  empty  -  0 0 0 0 0 0 0 0 0  0  0 0 0 0 0  0 0 0  1 1 1  0 0 0 0 0\n")
    with pytest.raises(BeliefSceneError, match=r"empty\.house: empty building"):
        load_house(path)


def test_scene_json_missing_field(tmp_path: Path):
    room = _room()
    del room["bounds"]
    path = _write(tmp_path, _scene([room]))
    with pytest.raises(BeliefSceneError, match=r"scene\.json \(rooms/0\): invalid scene JSON: 'bounds' is a required"):
        load_scene(path)


def test_scene_json_object_missing_position(tmp_path: Path):
    path = _write(tmp_path, _scene([_room(objects=[{"id": "o1", "label": "bed"}])]))
    with pytest.raises(BeliefSceneError, match=r"\(rooms/0/objects/0\): invalid scene JSON: 'position'"):
        load_scene(path)


def test_scene_json_nan_coordinates(tmp_path: Path):
    path = tmp_path / "nan.json"
    path.write_text(
        json.dumps(_scene([_room(objects=[{"id": "o1", "label": "bed", "position": [float("nan"), 1, 0]}])]))
    )
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match=r"nan\.json \(room r0, object o1\): object position or size is NaN"):
        scene = load_scene(path, issues)
    assert scene.num_objects == 0 and issues.counts == {"non-finite object": 1}


def test_object_outside_its_room(tmp_path: Path):
    path = _write(tmp_path, _scene([_room(objects=[{"id": "o7", "label": "chair", "position": [9.0, 1.0, 0.4]}])]))
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match=r"scene\.json \(room r0, object o7\): object centre .* outside"):
        scene = load_scene(path, issues)
    assert scene.num_objects == 0 and issues.counts == {"object outside room": 1}
    with pytest.raises(BeliefSceneError, match=r"\(room r0, object o7\)"):
        load_scene(path, Issues(strict=True))


def test_zero_area_room(tmp_path: Path):
    flat = _room(id="r1", bounds={"min": [4, 0, 0], "max": [4, 3, 2.5]})
    path = _write(tmp_path, _scene([_room(), flat]))
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match=r"scene\.json \(room r1\): room has zero floor area"):
        scene = load_scene(path, issues)
    assert [r.id for r in scene.rooms] == ["r0"]


def test_empty_building(tmp_path: Path):
    path = _write(tmp_path, _scene([]))
    with pytest.raises(BeliefSceneError, match=re.escape(f"{path}: empty building")):
        load_scene(path)


def test_unknown_label_is_kept_and_counted(tmp_path: Path):
    objects = [
        {"id": "o1", "label": "flux capacitor", "position": [1, 1, 1]},
        {"id": "o2", "label": "flux capacitor", "position": [2, 1, 1]},
        {"id": "o3", "label": "potted plant", "position": [3, 1, 0.3]},
        {"id": "o4", "label": "wall", "position": [0, 1, 1]},  # known, not a class: not "unknown"
    ]
    issues = Issues()
    scene = load_scene(_write(tmp_path, _scene([_room(objects=objects)])), issues)
    assert [o.label for o in scene.rooms[0].objects] == ["flux capacitor", "flux capacitor", "potted plant", "wall"]
    assert dict(issues.unknown_labels) == {"flux capacitor": 2}
    assert "kept 2 objects with unknown labels (ignored by the model): flux capacitor (2)" in issues.summary()


def test_house_cut_off_inside_its_objects_warns_with_the_declared_count(tmp_path: Path):
    lines = TINY.read_text().splitlines()
    cut = next(i for i, line in enumerate(lines) if line.startswith("O  4"))
    path = tmp_path / "cut.house"
    path.write_text("\n".join(lines[:cut]) + "\nO  4 2 4  1.5")  # the last line is cut too
    issues = Issues()
    with pytest.warns(BeliefSceneWarning) as caught:
        scene = load_house(path, issues)
    messages = [str(w.message) for w in caught]
    expected = f"{path} (line 2): the file holds only 5 of the 7 objects its H line declares: cut off or damaged?"
    assert expected in messages
    assert issues.counts["truncated file"] == 1 and scene.num_objects == 4
    with pytest.raises(BeliefSceneError, match=r"cut\.house \(line \d+\): O line has 5 fields"):
        load_house(path, Issues(strict=True))


def test_house_cut_off_before_its_regions_names_every_shortfall(tmp_path: Path):
    lines = TINY.read_text().splitlines()
    path = tmp_path / "cut.house"
    path.write_text("\n".join(lines[:4]) + "\n")  # header, level and the first region only
    with pytest.warns(BeliefSceneWarning, match=r"holds only 0 of the 8 vertices, 0 of the 2 surfaces, 0 of the 7 "
                      r"objects, 0 of the 6 categories, 1 of the 3 regions its H line declares"):  # fmt: skip
        load_house(path)


def test_complete_house_gives_no_count_warning():
    issues = Issues()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeliefSceneWarning)
        load_house(TINY, issues)
    assert "truncated file" not in issues.counts


@pytest.mark.parametrize("name", ["scene.json", "house.house", "graph.npz", "graph.sparkdsg", "plain"])
def test_convert_given_a_folder_is_one_error(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str):
    folder = tmp_path / name
    folder.mkdir()
    assert main(["convert", str(folder), "--out", str(tmp_path / "out.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {folder}: ") and err.count("\n") == 1
    if name != "plain":
        assert "is a folder" in err


@pytest.mark.parametrize("kind", ["mp3d", "gibson", "scenes"])
def test_generate_given_a_folder_without_its_files_is_one_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str
):
    folder = tmp_path / "data"
    (folder / "sub.house").mkdir(parents=True)  # a folder named like a file is not a file
    (folder / "notes.txt").write_text("not data")
    assert main(["generate", kind, str(folder), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {folder}: folder has no .") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_generate_mp3d_expands_a_folder_of_houses(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    (tmp_path / "data" / "a").mkdir(parents=True)
    (tmp_path / "data" / "a" / "tiny.house").write_text(TINY.read_text())
    code = main(["generate", "mp3d", str(tmp_path / "data"), "--out", str(tmp_path / "out"), "--workers", "1"])
    assert code == 0 and "wrote" in capsys.readouterr().out
