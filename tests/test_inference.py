"""``load_run`` on damaged run folders and on folders of another grid, class set or model: one error naming the
file, never a traceback, and no code of a crafted checkpoint runs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError
from beliefscene.data.dataset import build_from_scenes
from beliefscene.io.scene_json import load_scene
from beliefscene.learning.batch import scene_to_batch
from beliefscene.learning.inference import load_run
from beliefscene.learning.models import build_model
from beliefscene.learning.run import shipped_model_dir
from scenes import house
from test_checkpoints import crafted_checkpoint

EXAMPLE = Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "field_test.json"


@pytest.fixture
def run(tmp_path: Path) -> Path:
    """A copy of the shipped model: a valid run folder (``config.json``, ``model.pt``, ``prior.npz``)."""
    folder = tmp_path / "run"
    shutil.copytree(shipped_model_dir(), folder)
    return folder


def _config(run: Path) -> dict[str, Any]:
    return dict(json.loads((run / "config.json").read_text()))


def test_the_copy_loads(run: Path):
    predictor = load_run(run)
    assert predictor.grid == 16 and predictor.prior.shape == (len(predictor.classes), 16, 16)


@pytest.mark.parametrize(("via", "name"), [("exec", r"builtins\.exec"), ("system", r"(posix|nt)\.system")])
def test_crafted_best_pt_runs_no_code(run: Path, tmp_path: Path, via: str, name: str):
    marker = tmp_path / "pwned"
    crafted_checkpoint(run / "best.pt", marker, via)
    with pytest.raises(BeliefSceneError, match=rf"best\.pt: refused to load: the file asks to run '{name}'"):
        load_run(run)
    assert not marker.exists()


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("", r"not valid JSON \(the file is empty\)"),
        (None, r"not valid JSON \(.*line 1"),  # None: the real config cut in half
        ("[1, 2]", r"a JSON list, not an object"),
        ('"conv"', r"a JSON str, not an object"),
        ('{"grid": 16, "classes": []}', r"no 'model' entry"),
        ('{"model": "conv", "model_params": [1], "grid": 16, "classes": []}', r"'model_params' is not an object"),
        ('{"model": "conv", "grid": "16", "classes": []}', r"'grid' is '16', not a whole number"),
        ('{"model": "conv", "grid": 16, "classes": "bed"}', r"'classes' is not a list of class names"),
        ('{"model": "cnn", "grid": 16, "classes": []}', r"unknown model 'cnn'"),
        ('{"model": "conv", "model_params": {"colour": 1}, "grid": 16, "classes": []}', r"cannot build model 'conv'"),
        ("[" * 100_000, r"not valid JSON \(nested too deeply\)"),
        ('{"model": "conv", "grid": 16, "classes": [], "search_prior_share": 1.5}', r"'search_prior_share' must be"),
        ('{"model": "conv", "grid": 16, "classes": [], "search_prior_share": "0.1"}', r"'search_prior_share' must be"),
        ('{"model": "conv", "grid": 16, "classes": [], "search_prior_share": true}', r"'search_prior_share' must be"),
    ],
    ids=[
        "empty",
        "cut",
        "list",
        "str",
        "no-model",
        "params",
        "grid",
        "classes",
        "model-name",
        "bad-params",
        "deep",
        "share-large",
        "share-text",
        "share-bool",
    ],
)
def test_damaged_config(run: Path, text: str | None, problem: str):
    config = run / "config.json"
    config.write_text(config.read_text()[:300] if text is None else text)
    with pytest.raises(BeliefSceneError, match=rf"config\.json: .*{problem}") as caught:
        load_run(run)
    assert "\n" not in str(caught.value)


def test_undecodable_config(run: Path):
    (run / "config.json").write_bytes(b"\xff\xfe{\x00}\x00")
    with pytest.raises(BeliefSceneError, match=r"config\.json: not a run config: cannot read it"):
        load_run(run)


def test_missing_or_damaged_prior(run: Path):
    prior = run / "prior.npz"
    good = prior.read_bytes()
    prior.write_bytes(good[: len(good) // 2])
    with pytest.raises(BeliefSceneError, match=r"prior\.npz: damaged or not an \.npz archive"):
        load_run(run)
    prior.write_bytes(b"")
    with pytest.raises(BeliefSceneError, match=r"prior\.npz: damaged or not an \.npz archive"):
        load_run(run)
    np.savez(prior, prior=np.zeros((35, 16, 16)))
    with pytest.raises(BeliefSceneError, match=r"prior\.npz: not a run's prior: no 'uniform' array"):
        load_run(run)
    np.savez(prior, prior=np.zeros((35, 8, 8)), uniform=np.zeros(35))
    with pytest.raises(BeliefSceneError, match=r"prior\.npz: prior has shape \[35, 8, 8\] .* 35 classes on a 16 x 16"):
        load_run(run)
    np.savez(prior, prior=np.array([{"a": 1}], dtype=object), uniform=np.zeros(35))
    with pytest.raises(BeliefSceneError, match=r"prior\.npz: damaged or not an \.npz archive \(.*pickle"):
        load_run(run)
    prior.unlink()
    with pytest.raises(BeliefSceneError, match=r"run: no prior\.npz"):
        load_run(run)


def test_damaged_checkpoint(run: Path):
    weights = run / "model.pt"
    weights.write_bytes(weights.read_bytes()[:1000])
    with pytest.raises(BeliefSceneError, match=r"model\.pt: cannot read checkpoint: damaged"):
        load_run(run)
    weights.unlink()
    with pytest.raises(BeliefSceneError, match=r"run: no best\.pt or model\.pt checkpoint"):
        load_run(run)


@pytest.mark.parametrize(
    ("model", "params", "problem"),
    [
        ("search", {"num_classes": 20, "grid": 16}, r"\(another grid or class set\?\): \S+ has shape \[.*20"),
        ("search", {"num_classes": 35, "grid": 8}, r"\(another grid or class set\?\)"),
        ("base", {"num_classes": 35, "grid": 16}, r"\(another model\?\): parameters \d+ missing"),
    ],
    ids=["classes", "grid", "model"],
)
def test_weights_of_another_run(run: Path, model: str, params: dict[str, Any], problem: str):
    torch.save({"model": build_model(model, **params).state_dict()}, run / "best.pt")
    fit = r"best\.pt: the weights do not fit the model of config\.json "
    with pytest.raises(BeliefSceneError, match=fit + problem):
        load_run(run)


def test_cli_names_the_damaged_file_in_one_line(run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    (run / "config.json").write_text("[]")
    out = tmp_path / "completed.json"
    assert main(["predict", "--run", str(run), str(EXAMPLE), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert errors == [f"error: {run / 'config.json'}: not a run config: a JSON list, not an object"]
    assert "Traceback" not in err and not out.exists()


def test_search_prior_share_mixes_the_class_prior(run: Path):
    """``search_prior_share`` a: search = (1 - a) q + a prior_c / sum(prior_c); still a distribution per class."""
    config = _config(run)
    config["search_prior_share"] = 0.0
    (run / "config.json").write_text(json.dumps(config))
    plain = load_run(run)
    batch = scene_to_batch(load_scene(EXAMPLE), plain.grid)
    q = plain.predict_outputs(batch).search.numpy()
    config["search_prior_share"] = 0.3
    (run / "config.json").write_text(json.dumps(config))
    mixed = load_run(run)
    got = mixed.predict_outputs(batch).search.numpy()
    prior = mixed.prior / mixed.prior.sum(axis=(1, 2), keepdims=True)
    assert np.allclose(got, 0.7 * q + 0.3 * prior[None], atol=1e-6)
    assert np.allclose(got.sum(axis=(2, 3)), 1.0, atol=1e-5)
    assert not np.allclose(got, q, atol=1e-3)


def test_search_prior_of_a_class_never_seen_is_even(run: Path):
    predictor = load_run(run)
    predictor.prior[0] = 0.0
    even = predictor.search_prior()[0]
    assert np.allclose(even, 1.0 / even.size)


def test_choose_prior_share_picks_the_cheapest_and_writes_it(run: Path, tmp_path: Path):
    from beliefscene.lab import prior_share as choose_prior_share

    data = tmp_path / "data"
    build_from_scenes(iter([house(f"h{i}") for i in range(4)]), data, "test", workers=1)
    result = choose_prior_share.measure(run, data, "all", (0.0, 0.5))
    costs = {share: row["search_cost"] for share, row in result["by_share"].items()}
    assert set(costs) == {"0", "0.5"} and result["hidden_objects"] > 0
    assert costs[f"{result['chosen']:g}"] == min(costs.values())
    argv = [str(run), "--data", str(data), "--split", "all", "--shares", "0", "0.5", "--write"]
    assert choose_prior_share.main(argv) == 0
    assert load_run(run).search_prior_share == result["chosen"]


@pytest.mark.parametrize("share", [0.0, 0.3])
@pytest.mark.parametrize("chunk", [1, 2, 1000])
def test_chunked_search_maps_equal_the_whole_forward(run: Path, chunk: int, share: float):
    """``predict_scene_search`` (rooms decoded ``chunk`` at a time, only the asked classes) gives the search
    maps of the unchunked forward pass, prior share included."""
    config = _config(run)
    config["search_prior_share"] = share
    (run / "config.json").write_text(json.dumps(config))
    predictor = load_run(run)
    scene = load_scene(EXAMPLE)
    assert len(scene.rooms) > 2
    _occupancy, whole = predictor.predict_scene_outputs(scene)
    columns = [0, 7, len(predictor.classes) - 1]
    got = predictor.predict_scene_search(scene, columns, chunk=chunk)
    assert got.shape == (len(scene.rooms), 3, predictor.grid, predictor.grid)
    assert np.allclose(got, whole[:, columns], rtol=1e-5, atol=1e-7)
