"""The command line's edge (issue 9): bad arguments and unwritable outputs are one line ``error: ...`` and
exit 2, checked before any work starts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from beliefscene.cli.main import main
from beliefscene.core import files


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.err


def _one_error_line(err: str) -> str:
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize(
    ("argv", "problem"),
    [
        (["generate", "procedural", "--workers", "-1"], "argument --workers: must be 0 or more, not -1"),
        (["generate", "procedural", "--seed", "-1"], "argument --seed: must be 0 or more, not -1"),
        (["generate", "procedural", "--buildings", "0"], "argument --buildings: must be at least 1, not 0"),
        (["generate", "procedural", "--buildings", "many"], "argument --buildings: expected a whole number"),
        (["generate", "procedural", "--samples-per-building", "0"], "--samples-per-building: must be at least 1"),
        (["generate", "procedural", "--grid", "1"], "argument --grid: must be between 2 and 1024, not 1"),
        (["generate", "procedural", "--grid", "100000"], "argument --grid: must be between 2 and 1024"),
        (["train", "--data", "DATA", "--batch-size", "0"], "argument --batch-size: must be at least 1, not 0"),
        (["train", "--data", "DATA", "--batch-size", "-4"], "argument --batch-size: must be at least 1, not -4"),
        (["train", "--data", "DATA", "--epochs", "0"], "argument --epochs: must be at least 1, not 0"),
        (["train", "--data", "DATA", "--lr", "nan"], "argument --lr: must be a finite number, not nan"),
        (["train", "--data", "DATA", "--lr", "-0.001"], "argument --lr: must be above 0"),
        (["train", "--data", "DATA", "--lr", "inf"], "argument --lr: must be a finite number"),
        (["train", "--data", "DATA", "--search-weight", "-1"], "argument --search-weight: must be 0 or more"),
        (["train", "--data", "DATA", "--seed", "-1"], "argument --seed: must be 0 or more, not -1"),
        (["train", "--data", "DATA", "--device", "bogus"], "argument --device: unknown device 'bogus'"),
        (["train", "--data", "DATA", "--device", "cuda:x"], "argument --device: unknown device 'cuda:x'"),
        (["train", "--data", "DATA", "--device", "cpu:0"], "argument --device: unknown device 'cpu:0'"),
        (["train", "--data", "DATA", "--device", "cuda:99"], "argument --device: cuda:99 asked for, but this machine"),
        (["predict", "SCENE.json", "--threshold", "nan"], "argument --threshold: must be a finite number"),
        (["predict", "SCENE.json", "--threshold", "1.5"], "argument --threshold: must be between 0 and 1"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], problem: str
) -> None:
    out = tmp_path / "out"
    code, err = _run([*argv, "--out", str(out)], capsys)
    assert code == 2 and problem in _one_error_line(err)
    assert not out.exists()


def test_cuda_without_cuda_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    code, err = _run(["train", "--data", "DATA", "--out", str(tmp_path / "run"), "--device", "cuda"], capsys)
    assert code == 2 and "argument --device: cuda asked for, but this machine has no CUDA device" in err
    _one_error_line(err)


def test_unknown_command_and_missing_argument_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["frobnicate"], capsys)[0] == 2
    code, err = _run(["convert", "x.json"], capsys)
    assert code == 2 and "the following arguments are required: --out" in _one_error_line(err)


def test_help_still_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["generate", "--help"]) == 0
    assert "--workers" in capsys.readouterr().out


def _scene(tmp_path: Path) -> Path:
    room = {"id": "r0", "bounds": {"min": [0, 0, 0], "max": [4, 3, 2.5]}}
    path = tmp_path / "scene.json"
    path.write_text(json.dumps({"rooms": [room]}))
    return path


def test_output_file_that_is_a_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "done.json").mkdir()
    code, err = _run(["convert", str(_scene(tmp_path)), "--out", str(tmp_path / "done.json")], capsys)
    assert (
        code == 2
        and _one_error_line(err) == f"error: {tmp_path / 'done.json'}: is a folder; expected a file name to write\n"
    )


def test_output_below_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "plain").write_text("a file")
    out = tmp_path / "plain" / "sub" / "done.json"
    code, err = _run(["convert", str(_scene(tmp_path)), "--out", str(out)], capsys)
    assert code == 2 and f"cannot write here: {tmp_path / 'plain'} is a file, not a folder" in _one_error_line(err)


def test_output_folder_that_is_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "data").write_text("a file")
    code, err = _run(["generate", "procedural", "--buildings", "1", "--out", str(tmp_path / "data")], capsys)
    assert code == 2 and "data: is a file; expected a folder to write" in _one_error_line(err)


def test_evaluate_checks_its_output_before_the_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "report.json").mkdir()
    argv = ["evaluate", "--run", str(tmp_path / "no-run"), "--data", str(tmp_path / "no-data")]
    code, err = _run([*argv, "--out", str(tmp_path / "report.json")], capsys)
    assert code == 2 and "report.json: is a folder" in _one_error_line(err)


def test_predict_checks_its_figures_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "figures").write_text("a file")
    argv = [
        "predict",
        str(_scene(tmp_path)),
        "--out",
        str(tmp_path / "done.json"),
        "--figures",
        str(tmp_path / "figures"),
    ]
    code, err = _run(argv, capsys)
    assert code == 2 and "figures: is a file; expected a folder" in _one_error_line(err)
    assert not (tmp_path / "done.json").exists()


def test_read_only_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(files.os, "access", lambda path, mode: False)  # tests may run as root
    code, err = _run(["convert", str(_scene(tmp_path)), "--out", str(tmp_path / "new" / "done.json")], capsys)
    assert code == 2 and f"cannot write here: folder {tmp_path} is not writable" in _one_error_line(err)


def test_a_failing_write_is_one_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def full(*_args: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "replace", full)
    with pytest.raises(files.BeliefSceneError, match=r"out\.json: cannot write: No space left on device"):
        files.atomic_write_text(tmp_path / "out.json", "{}")
    assert list(tmp_path.iterdir()) == []


def test_output_into_a_closed_pipe_ends_quietly(tmp_path: Path) -> None:
    """`beliefscene convert ... | head -0`: the reader is gone before anything is written; no traceback."""
    import subprocess
    import sys

    command = [
        sys.executable,
        "-m",
        "beliefscene.cli.main",
        "convert",
        str(_scene(tmp_path)),
        "--out",
        str(tmp_path / "o.json"),
    ]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()  # like `head` exiting: every write of the command meets a closed pipe
    err = process.stderr.read().decode()
    assert process.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err
    assert (tmp_path / "o.json").is_file()  # the work was done; only the printing stopped


def test_broken_pipe_in_a_command_is_exit_141_without_a_message(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import beliefscene.cli.commands

    def gone(_args: object) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(beliefscene.cli.commands, "cli_convert", gone)
    assert main(["convert", str(_scene(tmp_path)), "--out", str(tmp_path / "o.json")]) == 141
    assert capsys.readouterr().err == ""


def test_choices_come_from_the_registries(capsys: pytest.CaptureFixture[str]) -> None:
    from beliefscene.data.dataset import SPLITS
    from beliefscene.io.registry import SOURCES
    from beliefscene.learning.metrics import OBJECT_METRICS, ROOM_METRICS
    from beliefscene.learning.models import MODELS
    from beliefscene.learning.train import LOSSES, PRESETS
    from beliefscene.pipeline.complete import PROPOSE_MODES

    code, err = _run(["train", "--data", "d", "--out", "r", "--model", "nonsense"], capsys)
    assert code == 2 and "argument --model: invalid choice: 'nonsense'" in _one_error_line(err)
    assert all(repr(name) in err for name in MODELS)
    expected = {
        "generate": ["procedural", *SOURCES],
        "train": [*MODELS, *PRESETS, *LOSSES],
        "evaluate": [*SPLITS, "all", *ROOM_METRICS, *OBJECT_METRICS],
        "predict": list(PROPOSE_MODES),
    }
    for command, names in expected.items():
        assert main([command, "--help"]) == 0
        text = " ".join(capsys.readouterr().out.split())
        assert all(name in text for name in names), (command, names)


def test_building_the_parser_imports_no_registry() -> None:
    import subprocess
    import sys

    code = "import sys; from beliefscene.cli.parser import build_parser; build_parser(); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_every_source_kind_has_a_loader_and_generate_reads_dsg(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from beliefscene.core.errors import BeliefSceneError
    from beliefscene.io.registry import SOURCES, _loader

    assert all(callable(_loader(kind)) for kind in SOURCES)
    with pytest.raises(BeliefSceneError, match="unknown source kind 'nope'"):
        _loader("nope")
    pytest.importorskip("spark_dsg")
    from beliefscene.io.dsg_writer import save_dsg
    from dsg_graphs import hydra_graph

    save_dsg(hydra_graph(3), tmp_path / "graph.sparkdsg")
    assert main(["generate", "dsg", str(tmp_path), "--out", str(tmp_path / "data"), "--workers", "1"]) == 0
    assert "wrote" in capsys.readouterr().out and (tmp_path / "data" / "meta.json").is_file()


def test_evaluate_search_states_its_cost_and_refuses_too_many_episodes(tmp_path: Path, capsys, monkeypatch) -> None:
    """``--seeds 100000000`` (issue 32): one line with the episode count, the estimate and the limit, exit 2;
    a run within the limit states its count and estimate before the model loads (here: fails to)."""
    from beliefscene.cli.commands import MAX_SEARCH_EPISODES
    from beliefscene.core.errors import BeliefSceneError
    from beliefscene.io.scene_json import save_scene
    from beliefscene.learning import inference
    from scenes import house

    def no_model(_run: object) -> None:
        raise BeliefSceneError("no model in this test")

    scene, out = tmp_path / "house.json", tmp_path / "report.json"
    save_scene(house(), scene)
    code, err = _run(["evaluate-search", "--data", str(scene), "--seeds", "100000000", "--out", str(out)], capsys)
    assert code == 2 and not out.exists()
    assert "episodes, about" in _one_error_line(err) and f"more than the limit of {MAX_SEARCH_EPISODES:,}" in err
    assert "--force" in err
    monkeypatch.setattr(inference, "load_run", no_model)
    assert main(["evaluate-search", "--data", str(scene), "--seeds", "2", "--out", str(out)]) == 2
    assert capsys.readouterr().out.startswith("evaluate-search: 1 building, ") and not out.exists()
    code, err = _run(["evaluate-search", "--data", str(scene), "--seeds", "100000000", "--force", "--out", str(out)],
                     capsys)  # fmt: skip
    assert (code, err) == (2, "error: no model in this test\n")  # --force: past the limit, to the model
