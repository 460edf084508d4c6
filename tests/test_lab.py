"""``beliefscene lab``: every command is documented and rebuilds what the package ships, byte for byte."""

from __future__ import annotations

import importlib
import json
import re
import shutil
from pathlib import Path

import pytest
import torch

from beliefscene.cli.main import main
from beliefscene.lab import COMMANDS
from beliefscene.lab.common import resource_path
from beliefscene.learning.checkpoints import load_checkpoint
from beliefscene.learning.run import shipped_model_dir


def test_every_command_has_a_main_and_its_own_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["lab", "--help"]) == 0
    listing = re.sub(r"-\s+", "-", capsys.readouterr().out)  # argparse wraps lines at hyphens
    for name, command in COMMANDS.items():
        assert name in listing
        assert callable(importlib.import_module(command.module).main), name
        assert main(["lab", name, "--help"]) == 0
        assert f"usage: beliefscene lab {name}" in capsys.readouterr().out


def test_a_bad_argument_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["lab", "derive-repeats", "--buildings", "many"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: beliefscene lab derive-repeats: argument --buildings") and "Traceback" not in err
    assert main(["lab", "no-such-experiment"]) == 2


def test_room_frequencies_rebuild_the_shipped_file(tmp_path: Path) -> None:
    out = tmp_path / "room_frequencies.json"
    assert main(["lab", "derive-room-frequencies", "--out", str(out)]) == 0
    assert out.read_bytes() == resource_path("room_frequencies.json").read_bytes()


def test_procthor_tables_rebuild_the_shipped_files(shared_data: Path, tmp_path: Path) -> None:
    source = shared_data / "procthor" / "placement-annotations.json"
    assert main(["lab", "derive-procthor-table", str(source), "--out-dir", str(tmp_path)]) == 0
    for name in ("placement.tsv", "objects.tsv"):
        assert (tmp_path / name).read_bytes() == resource_path(f"procthor/{name}").read_bytes(), name


def test_a_missing_annotation_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "none.json"
    assert main(["lab", "derive-procthor-table", str(missing), "--out-dir", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {missing}: cannot read the annotations")


def test_room_stats_read_the_real_homes(shared_data: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["lab", "derive-room-stats", str(shared_data)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# HM3D: 50 homes, 712 rooms") and "mp3d region 9 kitchen" in out


def test_export_reproduces_the_shipped_model_from_its_weights(tmp_path: Path) -> None:
    """A run holding the shipped weights (float32) and prior exports to the shipped files, byte for byte."""
    ship, run, data = shipped_model_dir(), tmp_path / "run", tmp_path / "data"
    run.mkdir()
    data.mkdir()
    state = load_checkpoint(ship / "model.pt", require=("model", "epoch", "val_loss"))
    weights = {k: (v.float() if v.is_floating_point() else v) for k, v in state["model"].items()}
    torch.save({"model": weights, "epoch": state["epoch"], "val_loss": state["val_loss"]}, run / "best.pt")
    shutil.copy(ship / "prior.npz", run / "prior.npz")
    shipped = json.loads((ship / "config.json").read_text("utf-8"))
    config = {k: v for k, v in shipped.items() if k != "exported_from"}
    (run / "config.json").write_text(json.dumps({**config, "data": str(data)}), "utf-8")
    meta = {"source": "procedural", "buildings_requested": 3000, "seed": 1}
    summary = {"graph_samples": 3000, "buildings": 3000}
    (data / "meta.json").write_text(json.dumps({**meta, "realism": True, "summary": summary}), "utf-8")
    out = tmp_path / "model"
    assert main(["lab", "export-model", str(run), "--out", str(out)]) == 0
    for name in ("model.pt", "prior.npz"):
        assert (out / name).read_bytes() == (ship / name).read_bytes(), name
    exported = json.loads((out / "config.json").read_text("utf-8"))
    assert exported["exported_from"] == {**shipped["exported_from"], "run": str(run)}
    assert exported == {**shipped, "exported_from": exported["exported_from"]}
