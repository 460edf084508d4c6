"""Issue 22 parts 4 and 5: the label cache, the ontology reader and the outputs, probed as a buggy
writer or an attacker would (hostile cache files, concurrent writers, device files, forged log lines)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.core.completion import Completion
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues, escape
from beliefscene.core.files import atomic_write_text, check_output_file, check_output_folder
from beliefscene.core.labels import CLASSES
from beliefscene.figures.floorplan import plot_floorplan
from beliefscene.io.scene_json import save_scene
from beliefscene.ontology import label_cache
from beliefscene.ontology.core import default_ontology, load_ontology, ontology_to_json
from beliefscene.ontology.label_cache import CACHE_FORMAT, read_cache_file, save_cache_file
from beliefscene.ontology.vocabulary import OpenVocabulary
from beliefscene.pipeline.complete import figure_names, write_figures
from scenes import house

SIZE = len(CLASSES) + 1
KEY = "k" * 16
EXAMPLE = Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "field_test.json"


def _cache(path: Path, entries: dict[str, object], key: str = KEY) -> Path:
    path.write_text(json.dumps({"format": CACHE_FORMAT, "entries": {key: entries}}))
    return path


def _values(best: int = 0, top: float = 0.6) -> list[float]:
    return [top if j == best else 0.1 + 0.001 * j for j in range(SIZE)]


# ----------------------------------------------------------------------------------- the label cache


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ("{not json", "not valid JSON"),
        ('{"format": "other/1", "entries": {}}', "not a beliefscene.label-cache/1 file"),
    ],
)
def test_a_hostile_cache_file_is_one_warning(tmp_path: Path, text: str, problem: str) -> None:
    path = tmp_path / "label-cache.json"
    path.write_text(text)
    entries, message = read_cache_file(path, KEY, SIZE)
    assert entries == {} and message is not None
    assert str(path) in message and problem in message and "ignored" in message


def test_invalid_entries_are_dropped_with_one_warning_naming_the_file(tmp_path: Path) -> None:
    bad: dict[str, object] = {
        "strings": ["nan"] * SIZE,
        "nan": [float("nan")] * SIZE,
        "above one": _values(3, 5.0),
        "short": _values()[:-1],
        "booleans": [True] * SIZE,
        "nested": [[0.5]] * SIZE,
        "not a list": 0.5,
    }
    path = _cache(tmp_path / "c.json", {"good": _values(), **bad})
    entries, message = read_cache_file(path, KEY, SIZE)
    assert entries == {KEY: {"good": _values()}}
    assert message is not None and str(path) in message and f"dropped {len(bad)} invalid" in message


def test_a_cache_above_the_size_cap_is_not_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _cache(tmp_path / "c.json", {f"label {i}": _values() for i in range(20)})
    monkeypatch.setattr(label_cache, "CACHE_MAX_BYTES", path.stat().st_size - 1)
    entries, message = read_cache_file(path, KEY, SIZE)
    assert entries == {} and message is not None and "larger than the limit of" in message and "; not read" in message


def test_a_written_cache_keeps_the_newest_labels_up_to_the_cap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(label_cache, "CACHE_MAX_LABELS", 10)
    path = _cache(tmp_path / "c.json", {"old": _values()}, key="other-key")
    save_cache_file(path, KEY, SIZE, {f"label {i:02d}": _values() for i in range(25)})
    data = json.loads(path.read_text())
    assert list(data["entries"]) == [KEY] and list(data["entries"][KEY]) == [f"label {i}" for i in range(15, 25)]


def _write_labels(path: str, worker: int) -> None:
    """One of the concurrent writers: 24 labels, saved one at a time."""
    for i in range(24):
        save_cache_file(Path(path), KEY, SIZE, {f"w{worker} label {i}": _values()})


def test_concurrent_writers_keep_every_label(tmp_path: Path) -> None:
    path = tmp_path / "label-cache.json"
    with ProcessPoolExecutor(8, mp_context=get_context("spawn")) as pool:
        list(pool.map(_write_labels, [str(path)] * 8, range(8)))
    entries, message = read_cache_file(path, KEY, SIZE)
    assert message is None and len(entries[KEY]) == 8 * 24


def test_a_forged_similarity_of_one_is_dropped(tmp_path: Path) -> None:
    plain = OpenVocabulary(cache=None)
    bed = CLASSES.index("bed")
    path = _cache(tmp_path / "c.json", {"widget": _values(bed, 1.0), "bed": _values(bed, 1.0)}, plain.cache_key)
    cached = OpenVocabulary(cache=path)
    with pytest.warns(BeliefSceneWarning, match=r"c\.json: dropped 1 label cache entries .* 'widget'"):
        matches = cached.match_many(["widget", "bed"])
    assert matches["bed"].target == "bed" and matches["widget"].similarity < 0.9999
    if cached.available:
        assert cached.loads == 1  # widget was embedded anew


def test_an_unwritable_cache_is_a_warning(tmp_path: Path) -> None:
    path = tmp_path / "label-cache.json"
    path.mkdir()  # a folder where the cache file goes: cannot be read nor replaced
    words = OpenVocabulary(cache=path)
    if not words.available:
        pytest.skip("the embedding extra is not installed")
    with pytest.warns(BeliefSceneWarning) as caught:
        match = words.match("paperback")
    assert match is not None and match.target == "book"
    messages = [str(w.message) for w in caught]
    assert any("cannot write the label cache" in m for m in messages) and path.is_dir()


# --------------------------------------------------------------------------------- the ontology file


def test_a_huge_integer_in_the_matrix_is_one_short_error(tmp_path: Path) -> None:
    data = ontology_to_json(default_ontology())
    data["matrix"][0][0] = 10**4000
    path = tmp_path / "o.json"
    path.write_text(json.dumps(data))
    with pytest.raises(BeliefSceneError, match=r"o\.json: 'matrix'\[0\]\[0\]") as info:
        load_ontology(path)
    assert len(str(info.value)) < 200 + len(str(path))


def test_an_ontology_sharing_nothing_with_the_model_warns(tmp_path: Path) -> None:
    data = {"format": "beliefscene.ontology/1", "rooms": ["cockpit", "bridge"], "classes": ["x", "y"]}
    path = tmp_path / "foreign.json"
    path.write_text(json.dumps({**data, "matrix": [[0.1, 0.2], [0.3, 0.4]]}))
    with pytest.warns(BeliefSceneWarning) as caught:
        load_ontology(path)
    messages = [str(w.message) for w in caught]
    assert any("only 0 of the model's 35 classes" in m and "not model classes: x, y" in m for m in messages)
    assert any("2 of its 2 room types are not room types beliefscene knows" in m for m in messages)


def test_the_shipped_ontology_loads_without_a_warning(tmp_path: Path) -> None:
    path = tmp_path / "o.json"
    path.write_text(json.dumps(ontology_to_json(default_ontology())))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_ontology(path)


# ----------------------------------------------------------------------------------------- outputs


def test_the_floor_plan_replaces_a_symlink_instead_of_writing_through_it(tmp_path: Path) -> None:
    target = tmp_path / "elsewhere.txt"
    target.write_text("keep me")
    (tmp_path / "figs").mkdir()
    link = tmp_path / "figs" / "floorplan.png"
    link.symlink_to(target)
    plot_floorplan(house(), link)
    assert not link.is_symlink() and link.read_bytes()[:4] == b"\x89PNG" and target.read_text() == "keep me"


def test_distinct_room_ids_get_distinct_figure_names() -> None:
    ids = ["a/b", "a_b", "a b", "A_B", "a_b", "x" * 300, "", "../up"]
    names = figure_names(ids)
    assert len({n.lower() for n in names}) == len(ids)
    assert names[1] == "room_a_b.png" and names[0].startswith("room_a_b-") and names[0] != names[2]
    assert all("/" not in n and len(n) < 120 for n in names)
    assert figure_names(ids) == names  # the same scene, the same names


def _completion(room_ids: list[str]) -> Completion:
    template = house().rooms[0]
    rooms = tuple(replace(template, id=room_id) for room_id in room_ids)
    scene = replace(house(), rooms=rooms, edges=())
    heatmaps = np.zeros((len(rooms), len(CLASSES), 16, 16), np.float32)
    return Completion(scene, scene, heatmaps, CLASSES, 0)


def test_write_figures_writes_one_file_per_room_id(tmp_path: Path) -> None:
    paths = write_figures(_completion(["a/b", "a_b", "a b"]), tmp_path / "figs")
    written = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert len(paths) == len(written) == 5 and sorted(p.name for p in paths) == written


def test_write_figures_above_the_limit_draws_the_floor_plan_only(tmp_path: Path) -> None:
    with pytest.warns(BeliefSceneWarning, match=r"3 rooms, more than the figure limit 2.*--figures-limit 3"):
        paths = write_figures(_completion(["r0", "r1", "r2"]), tmp_path / "figs", limit=2)
    assert sorted(p.name for p in paths) == ["floorplan.png", "scene3d.html"]
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["floorplan.png", "scene3d.html"]


def test_predict_figures_limit_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    figures = tmp_path / "figs"
    args = ["predict", str(EXAMPLE), "--out", str(tmp_path / "c.json"), "--figures", str(figures)]
    with pytest.warns(BeliefSceneWarning, match="more than the figure limit 2"):
        assert main([*args, "--figures-limit", "2", "--propose", "never"]) == 0
    assert f"figures -> {figures} (2 files)" in capsys.readouterr().out
    assert main([*args, "--figures-limit", "0"]) == 2
    assert "--figures-limit" in capsys.readouterr().err


def test_a_fifo_is_refused_as_an_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    link = tmp_path / "link.json"
    link.symlink_to(fifo)
    for path in (fifo, link):
        with pytest.raises(BeliefSceneError, match="is a device, FIFO or socket"):
            atomic_write_text(path, "{}")
        with pytest.raises(BeliefSceneError, match="is a device, FIFO or socket"):
            check_output_file(path)
    scene = tmp_path / "scene.json"
    save_scene(house(), scene)
    assert main(["convert", str(scene), "--out", str(fifo)]) == 2
    assert "is a device, FIFO or socket" in capsys.readouterr().err
    assert fifo.is_fifo() and link.is_symlink()


def _unwritable(tmp_path: Path) -> Path:
    """A folder nobody can write in: read-only to a user, ``/proc`` for root (``os.access`` says yes)."""
    if os.geteuid() == 0:
        if not Path("/proc/self").is_dir():
            pytest.skip("no /proc")
        return Path("/proc")
    folder = tmp_path / "read-only"
    folder.mkdir(mode=0o500)
    return folder


@pytest.mark.parametrize(
    "command",
    [
        ["predict", "SCENE", "--out", "OUT"],
        ["convert", "SCENE", "--out", "OUT"],
        ["search", "SCENE", "--target", "bed", "--out", "OUT"],
        ["evaluate-search", "--data", "SCENE", "--out", "OUT"],
    ],
)
def test_an_unwritable_out_fails_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str]
) -> None:
    scene = tmp_path / "scene.json"
    save_scene(house(), scene)
    out = _unwritable(tmp_path) / "beliefscene-out.json"
    argv = [str(scene) if a == "SCENE" else str(out) if a == "OUT" else a for a in command]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "cannot write here" in err and err.count("\n") == 1
    with pytest.raises(BeliefSceneError, match="cannot write here"):
        check_output_folder(out.parent / "figures")


# ------------------------------------------------------------------------------- control characters


def test_escape_keeps_text_and_escapes_control_characters() -> None:
    assert escape("a\nerror: fake line") == "a\\nerror: fake line"
    assert escape("\x1b[31mred\u2028\u202e\t") == "\\x1b[31mred\\u2028\\u202e\\t"
    assert escape("chaise longue, é, 中, C:\\dir") == "chaise longue, é, 中, C:\\dir"
    assert escape(escape("x\ny")) == escape("x\ny")


def test_errors_warnings_and_summaries_are_one_line() -> None:
    assert "\n" not in str(BeliefSceneError("label 'a\nerror: fake'", "dir\n/f.json", "room\r1"))
    assert str(BeliefSceneWarning("a\nwarning: fake")) == "a\\nwarning: fake"
    issues = Issues()
    issues.unknown_labels["a\nerror: fake line"] += 1
    assert "\n" not in issues.unknown_labels_line()


def test_the_command_line_prints_no_forged_line(tmp_path: Path) -> None:
    forged = "a\nerror: fake line"
    scene = replace(house(forged), rooms=tuple(replace(r, type=forged) for r in house().rooms))
    path = tmp_path / "scene.json"
    save_scene(scene, path)
    run = subprocess.run(
        [sys.executable, "-m", "beliefscene.cli.main", "convert", str(path), "--out", str(tmp_path / "o.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    lines = (run.stdout + run.stderr).splitlines()
    assert not any(line.startswith("error: fake") for line in lines) and "a\\nerror: fake line" in run.stdout
