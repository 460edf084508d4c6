"""Issue 32 items 2-4: readers that cannot be made to hang or explode, text that is not text, and all
outputs of a run or none. Every crafted file is small; the two cases whose regression would take gigabytes
(a YAML "billion laughs", aliasing object arrays of depth 9) run in a subprocess under an address-space
limit, so a regression fails the test instead of taking the machine down."""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import textwrap
import warnings
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.core import limits
from beliefscene.core.errors import WARNINGS_PER_KIND, BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.core.files import (
    atomic_write_text,
    check_output_file,
    load_yaml,
    read_input_bytes,
    read_json,
    staged_outputs,
    write_folder_atomically,
)
from beliefscene.core.labels import CLASSES
from beliefscene.io import gibson
from beliefscene.io.kinds import kind_of
from beliefscene.io.mp3d import load_house
from beliefscene.io.scene_json import load_scene, save_scene
from beliefscene.navigation.connectivity import connectivity_for
from beliefscene.ontology.cache import QueryCache
from beliefscene.ontology.label_cache import CACHE_FORMAT, read_cache_file, save_cache_file
from beliefscene.ontology.vocabulary import OpenVocabulary, _compound_head, parse_label
from scenes import house

TINY = Path(__file__).resolve().parent / "fixtures" / "tiny.house"
SRC = Path(__file__).resolve().parents[1] / "src"
SIZE = len(CLASSES) + 1
KEY = "k" * 16


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeliefSceneWarning)
        yield


def _two_rooms(path: Path, label: str = "bed") -> Path:
    rooms = [
        {"id": "r0", "type": "bedroom", "bounds": {"min": [0, 0, 0], "max": [4, 4, 3]},
         "objects": [{"id": "o0", "label": label, "position": [1, 1, 0.5]}]},
        {"id": "r1", "type": "kitchen", "bounds": {"min": [4, 0, 0], "max": [8, 4, 3]}, "objects": []},
    ]  # fmt: skip
    path.write_text(json.dumps({"format": "beliefscene.scene/1", "rooms": rooms, "edges": [["r0", "r1"]]}))
    return path


def _npz(path: Path, value: object) -> Path:
    """A 3DSG-like ``.npz``: ``output.npy`` is a 0-d object array holding ``value`` (pickled)."""
    buffer = io.BytesIO()
    array = np.empty((), dtype=object)
    array[()] = value
    np.lib.format.write_array(buffer, array, allow_pickle=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("output.npy", buffer.getvalue())
    return path


def _laughs(depth: int) -> str:
    lines = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    lines += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]" for k in range(1, depth)]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- non-regular files, sizes


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe.json"
    os.mkfifo(path)
    return path


def test_a_fifo_or_device_is_refused_before_reading(fifo: Path) -> None:
    for path in (fifo, Path("/dev/zero")):
        if not path.exists():
            continue
        with pytest.raises(BeliefSceneError, match="is a device, FIFO or socket, not a regular file"):
            read_input_bytes(path, "scene JSON")
        with pytest.raises(BeliefSceneError, match="not a regular file"):
            read_json(path)
    assert kind_of(fifo) == "scenes"  # sniffing the header does not open (and block on) the FIFO


def test_every_reader_refuses_a_fifo(fifo: Path) -> None:
    house_fifo, npz_fifo = fifo.with_name("pipe.house"), fifo.with_name("pipe.npz")
    os.mkfifo(house_fifo)
    os.mkfifo(npz_fifo)
    with _quiet():
        scene = load_house(TINY)
    readers = [
        lambda: load_scene(fifo),
        lambda: load_house(house_fifo),
        lambda: gibson.read_npz(npz_fifo),
        lambda: connectivity_for(scene, fifo),
    ]
    for read in readers:
        with pytest.raises(BeliefSceneError, match="FIFO"):
            read()


def test_a_file_over_the_size_limit_is_refused_naming_the_limit(tmp_path: Path) -> None:
    path = tmp_path / "big.json"
    path.write_text("[" + "0," * 600 + "0]")
    with pytest.raises(BeliefSceneError, match=r"larger than the limit of 0\.001 MB for a scene JSON file"):
        read_input_bytes(path, "scene JSON", max_bytes=1000)


def test_the_cli_refuses_a_fifo_connectivity_before_any_work(
    tmp_path: Path, fifo: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = _two_rooms(tmp_path / "scene.json")
    args = ["search", str(scene), "--target", "bed", "--out", str(tmp_path / "plan.json"), "--connectivity"]
    for special in (str(fifo), "/dev/zero"):
        assert main([*args, special]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"error: --connectivity: {special} is a device, FIFO or socket, not a regular file; refusing "
                       "to read it"]  # fmt: skip
    assert not (tmp_path / "plan.json").exists()


# --------------------------------------------------------------------------------------------------- YAML


def test_yaml_aliases_are_read_within_the_bound(tmp_path: Path) -> None:
    data = load_yaml("a: &x [1, 2]\nb: *x\nc: *x\n", tmp_path / "b.yaml")
    assert data == {"a": [1, 2], "b": [1, 2], "c": [1, 2]}


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (_laughs(5), "expand to more than 5 000 values"),
        ("a: &a [1, *a]\n", "expand to more than 5 000 values"),  # a list inside itself
        ("a: !!python/object:os.system ls\n", "not valid YAML"),
    ],
)
def test_a_yaml_bomb_is_refused_naming_the_limit(tmp_path: Path, text: str, problem: str) -> None:
    with pytest.raises(BeliefSceneError, match=problem):
        load_yaml(text, tmp_path / "b.yaml", max_items=5000)


_UNDER_A_LIMIT = """
import resource, sys, pickle
resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, 1_500_000_000))
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import load_yaml
from beliefscene.io.gibson import read_npz
try:
    {call}
except BeliefSceneError as error:
    print("refused:", error)
"""


@pytest.mark.parametrize("case", ["yaml", "npz"])
def test_a_depth_9_bomb_is_refused_under_a_memory_limit(tmp_path: Path, case: str) -> None:
    if case == "yaml":
        (tmp_path / "laughs.yaml").write_text(_laughs(9) + "floors: {0: {grid_map_origin: *a8}}\n")
        call = f"load_yaml(open({str(tmp_path / 'laughs.yaml')!r}).read(), 'laughs.yaml')"
    else:
        level: object = np.arange(10.0)
        for _ in range(8):
            array = np.empty(10, dtype=object)
            array[:] = [level] * 10
            level = array
        room = {"id": 1, "scene_category": "bedroom", "location": level, "size": [4.0, 4.0, 3.0]}
        call = f"read_npz({str(_npz(tmp_path / 'alias.npz', {'room': {1: room}, 'object': {}}))!r})"
    script = textwrap.dedent(_UNDER_A_LIMIT).format(call=call)
    env = {**os.environ, "PYTHONPATH": str(SRC), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "refused:" in done.stdout and "more than 5 000 000" in done.stdout


# ---------------------------------------------------------------------------------------------------- .npz


def test_a_zip_bomb_is_refused_before_inflating(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _npz(tmp_path / "bomb.npz", {"room": {1: {"blob": bytes(2_000_000)}}, "object": {}})
    monkeypatch.setattr(gibson, "MAX_ARCHIVE_BYTES", 1_000_000)
    with pytest.raises(BeliefSceneError, match=r"members declare 0\.0 GB uncompressed, more than the limit of"):
        gibson.read_npz(path)


def test_shared_lists_of_a_real_file_are_kept(tmp_path: Path) -> None:
    shared = ["sit", "lie"]  # real 3DSG files share small lists (action affordances)
    rooms = {k: {"id": k, "scene_category": "bedroom", "location": [k * 5.0, 0.0, 1.5], "size": [4.0, 4.0, 3.0]}
             for k in (1, 2)}  # fmt: skip
    objects = {k: {"id": k, "class_": "bed", "location": [1.0 + (k - 10) * 5, 0.0, 0.5], "parent_room": k - 9,
                   "action_affordance": shared} for k in (10, 11)}  # fmt: skip
    data = gibson.read_npz(_npz(tmp_path / "ok.npz", {"room": rooms, "object": objects}))
    assert len(data["object"]) == 2


# ------------------------------------------------------------------------------------------------- .house


def test_duplicate_region_lines_are_one_warning(tmp_path: Path) -> None:
    lines = TINY.read_text().splitlines()
    regions = [line for line in lines if line.startswith("R ")]
    at = lines.index(regions[-1]) + 1
    lines[at:at] = regions
    path = tmp_path / "dup.house"
    path.write_text("\n".join(lines) + "\n")
    issues = Issues()
    with _quiet():
        load_house(path, issues)
    assert issues.counts["duplicate line"] == 1
    assert issues.examples["duplicate line"].endswith(
        f"{len(regions)} R lines repeat an earlier line's index; the later ones are kept: 0 (line {at + 1}), "
        f"1 (line {at + 2}), 2 (line {at + 3})"
    )


def test_the_real_house_has_no_duplicate_lines(shared_data: Path) -> None:
    issues = Issues()
    with _quiet():
        load_house(shared_data / "mp3d" / "17DRP5sb8fy.house", issues)
    assert "duplicate line" not in issues.counts


# --------------------------------------------------------------------------------------- summarised warnings


def test_many_problems_of_a_kind_are_a_few_lines() -> None:
    issues = Issues()
    with pytest.warns(BeliefSceneWarning) as caught:
        for k in range(50):
            issues.report("bad room", f"room {k} is bad", "f.json")
    assert len(caught) == WARNINGS_PER_KIND + 1 and issues.counts["bad room"] == 50
    assert "the rest are counted, not shown" in str(caught[-1].message)
    assert issues.summary().startswith("skipped 50 x bad room (first: f.json: room 0 is bad)")


def test_a_map_of_many_unknown_rooms_is_one_warning(tmp_path: Path) -> None:
    scene = load_scene(_two_rooms(tmp_path / "scene.json"))
    rooms = {0: {"id": 0, "connected_room_ids": [1]}, 1: {"id": 1, "connected_room_ids": [0]}}
    rooms.update({k: {"id": k, "connected_room_ids": []} for k in range(100, 400)})
    floor = {"grid_map_origin": [0, 0], "grid_map_resolution": [0.01, 0.01], "ground_z": 0, "rooms": rooms}
    path = tmp_path / "building.yaml"
    path.write_text(json.dumps({"floors": {0: floor}}))  # JSON is YAML
    with pytest.warns(BeliefSceneWarning) as caught:
        connectivity = connectivity_for(scene, path)
    lines = [str(w.message) for w in caught if "not in scene" in str(w.message)]
    assert lines == [f"{path}: 300 rooms are not in scene scene (r100, r101, r102, r103, r104, ...); their doors "
                     "are skipped"]  # fmt: skip
    assert [frozenset(p.rooms) for p in connectivity.portals] == [frozenset(("r0", "r1"))]


# ------------------------------------------------------------------------------------- command-line text


@pytest.mark.parametrize(
    ("extra", "problem"),
    [
        (["--target", "be\udcffd"], r"--target: is not valid text: a lone surrogate '\udcff' at character 2"),
        (["--target", "bed\nerror: forged"], r"--target: holds a control character '\n' at character 3"),
        (["--target", "b" * 201], "--target: is 201 characters long, more than the limit of 200"),
        (["--start", "r0\x1b[2J"], r"--start: holds a control character '\x1b' at character 2"),
        (["--figure", "F" * 300 + ".png"], "--figure: holds a name of 304 bytes, more than the limit of 255"),
    ],
)
def test_bad_command_line_text_is_one_line_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], problem: str
) -> None:
    scene = _two_rooms(tmp_path / "scene.json")
    args = ["search", str(scene), "--target", "bed", "--out", str(tmp_path / "plan.json")]
    assert main([*args, *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and problem in err
    assert list(tmp_path.iterdir()) == [scene]


def test_an_output_name_too_long_for_its_temporary_is_refused(tmp_path: Path) -> None:
    assert check_output_file(tmp_path / ("p" * limits.OUTPUT_NAME_MAX_BYTES)).name
    with pytest.raises(BeliefSceneError, match=r"the name is 224 bytes long, more than the limit of 223"):
        check_output_file(tmp_path / ("p" * 224))
    with pytest.raises(BeliefSceneError, match="a folder name of 256 bytes, more than the limit of 255"):
        check_output_file(tmp_path / ("d" * 256) / "plan.json")


# ----------------------------------------------------------------------------------------------- labels


def test_compound_parsing_is_linear_in_the_label() -> None:
    lexicon = frozenset({"door", "frame", "bed"})
    assert _compound_head("doorframe", tuple(CLASSES), lexicon) == "frame"
    assert _compound_head("bed" + "x" * 2_000_000, tuple(CLASSES), lexicon) is None  # every cut: minutes
    assert parse_label("bed" + "x" * 2_000_000, CLASSES, lexicon).head is None


def test_a_label_over_the_limit_is_cut_with_one_warning(tmp_path: Path) -> None:
    path = _two_rooms(tmp_path / "scene.json", "bed" + "x" * 2_000_000)
    with pytest.warns(BeliefSceneWarning, match="1 labels longer than the limit of 200 characters were cut to it"):
        scene = load_scene(path)
    assert len(scene.rooms[0].objects[0].label) == limits.MAX_LABEL_CHARS


def test_the_label_cache_keeps_only_labels_that_pass_the_checks(tmp_path: Path) -> None:
    path = tmp_path / "label-cache.json"
    values = [0.5] * SIZE
    save_cache_file(path, KEY, SIZE, {"mug": values, "a\x1b[2Jb": values, "x" * 201: values, "\udcff": values})
    entries, problem = read_cache_file(path, KEY, SIZE)
    assert problem is None and list(entries[KEY]) == ["mug"]


def test_a_damaged_label_cache_is_rebuilt_once_with_one_warning(tmp_path: Path) -> None:
    key = OpenVocabulary(cache=None).cache_key
    path = tmp_path / "label-cache.json"
    good = [0.5] * SIZE
    path.write_text(json.dumps({"format": CACHE_FORMAT, "entries": {key: {"mug": good, "bad\x07": good, "x": [2]}}}))
    with pytest.warns(BeliefSceneWarning, match="dropped 2 invalid label cache entries") as caught:
        OpenVocabulary(cache=path).similarities(["mug"])
    assert len(caught) == 1
    assert read_cache_file(path, key, SIZE) == ({key: {"mug": good}}, None)  # rewritten without them
    with warnings.catch_warnings():
        warnings.simplefilter("error", BeliefSceneWarning)
        assert OpenVocabulary(cache=path).similarities(["mug"]) == {"mug": good}  # no second warning


def test_a_damaged_ontology_cache_is_rebuilt_with_one_warning(tmp_path: Path) -> None:
    path = tmp_path / "ontology-cache.json"
    path.write_text("{not json")
    with pytest.warns(BeliefSceneWarning, match="unreadable ontology cache; rebuilt"):
        cache = QueryCache(path)
    cache.put("k", [0.5])
    assert QueryCache(path).entries == {"k": [0.5]}


# ---------------------------------------------------------------------------------- all outputs, or none


def test_staged_outputs_are_all_written_or_none(tmp_path: Path) -> None:
    plan, figure = tmp_path / "plan.json", tmp_path / "fig.png"
    plan.write_text("old")
    with pytest.raises(BeliefSceneError, match="disk full"), staged_outputs():
        atomic_write_text(plan, "new")
        write_folder_atomically(tmp_path / "figs", lambda folder: (folder / "a.png").write_text("a"))
        raise BeliefSceneError("disk full", figure)
    assert plan.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]
    with staged_outputs():
        atomic_write_text(plan, "new")
        atomic_write_text(figure, "png")
        assert plan.read_text() == "old" and not figure.exists()  # in place only when all are written
    assert plan.read_text() == "new" and figure.read_text() == "png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png", "plan.json"]


def test_a_failed_figure_keeps_the_old_plan(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import beliefscene.figures.plan as plan_figure

    def full(*_args: object) -> None:
        atomic_write_text(tmp_path / "fig.png", "half")
        raise BeliefSceneError("cannot write: No space left on device", tmp_path / "fig.png")

    monkeypatch.setattr(plan_figure, "plot_plan", full)
    scene = tmp_path / "scene.json"
    save_scene(house(), scene)
    plan = tmp_path / "plan.json"
    plan.write_text('{"old": true}\n')
    args = ["search", str(scene), "--target", "bed", "--out", str(plan), "--figure", str(tmp_path / "fig.png")]
    with _quiet():
        assert main(args) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert plan.read_text() == '{"old": true}\n' and sorted(p.name for p in tmp_path.iterdir()) == [
        "plan.json",
        "scene.json",
    ]


def test_failed_figures_keep_the_old_completion(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import beliefscene.pipeline.complete as complete

    def full(*_args: object) -> None:
        raise BeliefSceneError("cannot write: No space left on device", tmp_path / "figs")

    monkeypatch.setattr(complete, "write_figures", full)
    scene = tmp_path / "scene.json"
    save_scene(house(), scene)
    out = tmp_path / "done.json"
    out.write_text("old")
    args = ["predict", str(scene), "--out", str(out), "--figures", str(tmp_path / "figs"), "--propose", "never"]
    with _quiet():
        assert main(args) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert out.read_text() == "old" and not (tmp_path / "done.heatmaps.npz").exists()
