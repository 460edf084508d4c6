import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch

from beliefscene.cli.main import main
from beliefscene.data.dataset import build_from_scenes
from beliefscene.learning.batch import BatchBuilder
from beliefscene.learning.evaluate import evaluate_run, format_tables
from beliefscene.learning.inference import load_run
from beliefscene.learning.models import build_model
from beliefscene.learning.train import TrainConfig, train
from scenes import house

TINY = {"num_classes": 35, "grid": 16, "hidden": 32, "dropout": 0.0}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    return build_from_scenes(iter([replace(house(f"h{i}")) for i in range(10)]), out, "test", workers=1)


def _config(dataset, **changes) -> TrainConfig:
    values = dict(data=str(dataset.path), model="base", model_params=TINY, epochs=6, batch_size=8, lr=3e-3, patience=50,
                  grid=16, classes=dataset.classes)  # fmt: skip
    values.update(changes)
    return TrainConfig(**values)


def test_model_output_shape_and_range(dataset) -> None:
    model = build_model("base", **TINY)
    out = model(BatchBuilder(dataset).build([0, 1, 2]))
    assert out.shape == (6, 35, 16, 16)
    assert float(out.min().detach()) >= 0.0 and float(out.max().detach()) <= 1.0


def test_a_few_steps_reduce_the_loss(dataset) -> None:
    torch.manual_seed(0)
    model = build_model("base", **TINY)
    batch = BatchBuilder(dataset).build(np.arange(8))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(30):
        loss = torch.nn.functional.mse_loss(model(batch), batch.targets)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.7 * losses[0]


def test_training_writes_the_run_and_resumes(dataset, tmp_path) -> None:
    run = tmp_path / "run"
    first = train(_config(dataset, epochs=3), run, quiet=True)
    assert first["epochs"] == 3
    for name in ("config.json", "best.pt", "last.pt", "history.csv", "history.json", "prior.npz", "training_curve.png"):
        assert (run / name).is_file(), name
    resumed = train(_config(dataset, epochs=5), run, resume=True, quiet=True)
    history = json.loads((run / "history.json").read_text())
    assert resumed["epochs"] == 5 and [h["epoch"] for h in history] == [0, 1, 2, 3, 4]
    assert history[-1]["val_loss"] < history[0]["val_loss"]


def test_cli_refuses_to_overwrite_a_run(dataset, tmp_path, capsys) -> None:
    run = tmp_path / "run"
    train(_config(dataset, epochs=1), run, quiet=True)
    assert main(["train", "--data", str(dataset.path), "--out", str(run)]) == 2
    assert "--resume" in capsys.readouterr().err


def test_evaluation_reports_every_metric_for_every_method(dataset, tmp_path) -> None:
    run = tmp_path / "run"
    train(_config(dataset, epochs=4), run, quiet=True)
    report = evaluate_run(run, dataset.path, "all")
    assert set(report["methods"]) == {"model", "prior", "uniform", "prior-planned", "uniform-planned"}
    for method in report["methods"].values():
        assert set(method) == {"wasserstein_2d", "energy_2d", "frobenius", "search_cost", "search_over_half",
                               "hit_at_10", "wasserstein_1d", "energy_1d"}  # fmt: skip
        assert set(method["search_cost"]) == {"mean", "variance", "skewness", "kurtosis"}
    # these ten buildings are identical, so the prior is the ground truth and must win
    prior, uniform = report["methods"]["prior"], report["methods"]["uniform"]
    assert prior["wasserstein_2d"]["mean"] < 1e-6 < uniform["wasserstein_2d"]["mean"]
    assert load_run(run).prior.shape == (35, 16, 16)
    # the planned baselines rank cells by the same maps with the model's plan: same occupancy metrics
    assert report["methods"]["prior-planned"]["wasserstein_2d"] == prior["wasserstein_2d"]
    costs = {name: m["search_cost"]["mean"] for name, m in report["methods"].items() if name != "model"}
    assert report["best_baseline"] == {"name": min(costs, key=costs.__getitem__), "search_cost": min(costs.values())}
    assert report["calibration"]["claims"] > 0 and 0.0 <= report["calibration"]["brier"] <= 1.0
    assert "ECE" in format_tables(report) and "Brier" in format_tables(report)


def test_torchrun_trains_data_parallel_on_cpu(dataset, tmp_path) -> None:
    """The same train command under ``torchrun --nproc_per_node=2`` (gloo backend) writes one run."""
    import os

    run = tmp_path / "ddp"
    launcher = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2"]
    command = [
        *launcher,
        "-m",
        "beliefscene.cli.main",
        "train",
        "--data",
        str(dataset.path),
        "--out",
        str(run),
        "--epochs",
        "2",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, env=env)  # hang guard
    assert result.returncode == 0, result.stderr[-2000:]
    history = json.loads((run / "history.json").read_text())
    assert [h["epoch"] for h in history] == [0, 1]
    assert (run / "best.pt").is_file() and result.stdout.count("run ") == 1  # only rank 0 reports


@pytest.mark.parametrize("widths", [(16, 300), (300, 16)])
def test_the_gcn_layers_equal_pyg_gcnconv(widths) -> None:
    from torch_geometric.nn import GCNConv
    from torch_geometric.nn.conv.gcn_conv import gcn_norm as pyg_gcn_norm

    from beliefscene.learning.models import NormalisedGCNConv, gcn_norm

    torch.manual_seed(0)
    reference, fast = GCNConv(*widths), NormalisedGCNConv(*widths)
    assert fast.state_dict().keys() == reference.state_dict().keys()
    fast.load_state_dict(reference.state_dict())
    x, edges = torch.randn(12, widths[0]), torch.randint(0, 12, (2, 40))  # with self loops and repeats
    normalised, weight = gcn_norm(edges, 12, torch.float32)
    assert torch.allclose(reference(x, edges), fast(x, normalised, weight), atol=1e-5)
    expected_edges, expected_weight = pyg_gcn_norm(edges, None, 12, add_self_loops=True)
    dense = torch.zeros(12, 12).index_put_(tuple(normalised), weight, accumulate=True)
    expected = torch.zeros(12, 12).index_put_(tuple(expected_edges), expected_weight, accumulate=True)
    assert torch.allclose(dense, expected, atol=1e-6)


def test_inference_does_not_import_pyg() -> None:
    """A search loads the model without PyG's package (its import is most of a cold start)."""
    code = (
        "import sys; from beliefscene.learning.inference import load_run; load_run(None); "
        "print('torch_geometric' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "False"


def test_the_spatial_branch_equals_plain_convolutions() -> None:
    from beliefscene.learning.models import SpatialBranch

    torch.manual_seed(0)
    branch = SpatialBranch(2 * 5, 8, 6, separable=True)
    for parameter in branch.parameters():  # the head starts at zero: give it weights to compare
        torch.nn.init.normal_(parameter, std=0.3)
    maps, features = torch.randn(3, 5, 16, 16), torch.randn(3, 5)
    broadcast = torch.cat([maps, features[:, :, None, None].expand(-1, -1, 16, 16)], dim=1)
    base = torch.randn(3, 2, 16 * 16)
    with torch.no_grad():
        expected = branch.net(broadcast)
        got = branch(maps, features)
        added = branch.head(branch.hidden(maps, features), slice(4, 6), base=base.clone())
    assert got.is_contiguous() and torch.allclose(got, expected, atol=1e-4)
    without_bias = (expected - branch.head_bias())[:, 4:6].flatten(2)
    assert torch.allclose(added, base + without_bias, atol=1e-4)


@pytest.mark.parametrize("name", ["search", "conv", "base"])
def test_inference_in_place_gives_the_maps_and_gradients_training_gives(name) -> None:
    from beliefscene.learning.batch import scene_to_batch
    from beliefscene.learning.models import build_model
    from scenes import house

    torch.manual_seed(0)
    model = build_model(name, num_classes=35, grid=16, hidden=16, dropout=0.0).eval()
    with torch.no_grad():
        for parameter in model.parameters():  # zero-initialised heads would hide a wrong order of terms
            parameter.add_(0.1 * torch.randn_like(parameter))
    batch = scene_to_batch(house(), 16)
    with torch.inference_mode():
        fast = model(batch, with_search=True)
    slow = model(batch, with_search=True)
    assert torch.allclose(fast.occupancy, slow.occupancy, atol=1e-6)
    assert torch.allclose(fast.search, slow.search, atol=1e-7)
    assert torch.allclose(slow.search.sum(dim=(2, 3)), torch.ones(2, 35), atol=1e-5)
    slow.search.log().sum().backward()  # the in-place additions leave autograd a valid graph
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in model.parameters() if p.requires_grad)


def test_runs_from_before_a_size_parameter_existed_load_with_its_old_value(dataset, tmp_path) -> None:
    from beliefscene.learning.inference import load_run

    run = tmp_path / "run"
    params = {**TINY, "spatial_channels": 8, "separable": False}
    train(_config(dataset, model="search", model_params=params, epochs=1), run, quiet=True)
    config = json.loads((run / "config.json").read_text())
    del config["model_params"]["separable"]  # written before the parameter existed
    (run / "config.json").write_text(json.dumps(config))
    predictor = load_run(run)
    assert not any(module.groups > 1 for module in predictor.model.modules() if isinstance(module, torch.nn.Conv2d))


def test_resume_honours_a_moved_dataset_and_names_ignored_flags(dataset, tmp_path, capsys) -> None:
    import shutil

    data = tmp_path / "moved"
    shutil.copytree(dataset.path, data)
    run = tmp_path / "run"
    train(_config(dataset, data=str(data), epochs=1), run, quiet=True)
    moved = tmp_path / "moved-again"
    data.rename(moved)
    args = ["train", "--data", str(moved), "--out", str(run), "--resume", "--epochs", "2", "--lr", "0.5"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "--lr ignored" in out
    config = json.loads((run / "config.json").read_text())
    assert config["data"] == str(moved.resolve()) and config["epochs"] == 2 and config["lr"] == 3e-3
    assert [h["epoch"] for h in json.loads((run / "history.json").read_text())] == [0, 1]


def test_resume_refuses_data_of_another_grid(dataset, tmp_path, capsys) -> None:
    run = tmp_path / "run"
    train(_config(dataset, epochs=1), run, quiet=True)
    other = build_from_scenes(iter([house("x0"), house("x1")]), tmp_path / "g8", "test", grid=8, workers=1)
    assert main(["train", "--data", str(other.path), "--out", str(run), "--resume"]) == 2
    assert "not the data this run was trained on" in capsys.readouterr().err


def test_a_run_killed_mid_training_resumes_with_a_consistent_history(dataset, tmp_path) -> None:
    """``train`` killed with SIGKILL (no clean-up at all) continues from last.pt with ``--resume``."""
    import signal
    import subprocess
    import sys
    import time

    run = tmp_path / "run"
    command = [sys.executable, "-m", "beliefscene.cli.main", "train", "--data", str(dataset.path), "--out", str(run),
               "--model", "base", "--epochs", "200"]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            history = run / "history.json"
            if history.is_file() and len(json.loads(history.read_text() or "[]")) >= 2:
                break
            time.sleep(0.2)
        else:
            pytest.fail("training wrote no history within 120 s")
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    done = len(json.loads((run / "history.json").read_text()))
    assert main(["train", "--data", str(dataset.path), "--out", str(run), "--resume", "--epochs", str(done + 2)]) == 0
    epochs = [h["epoch"] for h in json.loads((run / "history.json").read_text())]
    assert epochs == list(range(len(epochs))) and done + 1 <= len(epochs) <= done + 2


def test_fine_tuning_starts_from_the_shipped_weights(dataset, tmp_path, capsys) -> None:
    run = tmp_path / "tuned"
    args = ["train", "--data", str(dataset.path), "--out", str(run), "--init", "shipped", "--epochs", "1"]
    assert main([*args, "--lr", "1e-12"]) == 0  # a step too small to move the weights
    config = json.loads((run / "config.json").read_text())
    shipped = load_run(None)
    assert config["init"] == "shipped" and config["model"] == shipped.config["model"]
    tuned = dict(load_run(run).model.named_parameters())  # (batch-norm statistics do move in training)
    assert all(torch.allclose(tuned[k], v, atol=1e-6) for k, v in shipped.model.named_parameters())
    coarse = build_from_scenes(iter([house(f"g{i}") for i in range(3)]), tmp_path / "grid8", "test", grid=8, workers=1)
    capsys.readouterr()
    assert main(["train", "--data", str(coarse.path), "--out", str(tmp_path / "r8"), "--init", "shipped"]) == 2
    assert "--init has grid/classes (16, 35), the data (8, 35)" in capsys.readouterr().err


def test_for_model_takes_the_preset_and_replaces_only_the_values_given(dataset) -> None:
    from beliefscene.core.errors import BeliefSceneError
    from beliefscene.learning.train import PRESETS

    config = TrainConfig.for_model(dataset, "conv-ont", "paper", seed=3, epochs=7, lr=0.5)
    paper = PRESETS["paper"]
    assert (config.epochs, config.lr, config.seed, config.preset) == (7, 0.5, 3, "paper")
    assert (config.batch_size, config.loss, config.patience) == (paper["batch_size"], paper["loss"], paper["patience"])
    params = config.model_params or {}
    assert params["num_classes"] == len(dataset.classes) and params["grid"] == dataset.grid == config.grid
    assert params["ontology_source"] == "shipped" and len(params["ontology_matrix"]) == len(params["ontology_rooms"])
    assert config.data == str(dataset.path.resolve()) and config.classes == dataset.classes and config.init is None
    with pytest.raises(BeliefSceneError, match="unknown preset 'slow'"):
        TrainConfig.for_model(dataset, preset="slow")


def test_a_run_made_by_for_model_resumes_with_the_sizes_it_was_built_with(dataset, tmp_path) -> None:
    """The shipped architecture's sizes (``separable``) are in the config, so a resumed run (``demo --retrain``
    a second time) builds the same model; configs without them used to fail resuming with a size mismatch."""
    run = tmp_path / "run"
    config = TrainConfig.for_model(dataset, epochs=1, batch_size=8)
    train(config, run, quiet=True)
    summary = train(replace(config, epochs=2), run, resume=True, quiet=True)
    assert summary["epochs"] == 2 and json.loads((run / "config.json").read_text())["model_params"]["separable"]
