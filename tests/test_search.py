"""The search output: model head and loss, evaluation (search_over_half, per class), candidates."""

import json
from dataclasses import replace

import jsonschema
import numpy as np
import pytest
import torch

from beliefscene.composition.compose import CANDIDATES, expected_distance, place_blind_nodes
from beliefscene.composition.plans import HALF_SIZES, STRICT_FRACTION, half_size_prior, plan_scores
from beliefscene.core.heatmaps import cell_centres
from beliefscene.core.scene import BlindNode, Bounds, Room
from beliefscene.data.dataset import build_from_scenes
from beliefscene.io.scene_json import load_scene, scene_schema, scene_to_dict
from beliefscene.learning.batch import BatchBuilder
from beliefscene.learning.evaluate import evaluate_predictor, format_tables
from beliefscene.learning.inference import load_run
from beliefscene.learning.metrics import search_cost, search_over_half
from beliefscene.learning.models import CECI, build_model, search_loss
from beliefscene.learning.train import TrainConfig, train
from scenes import house

TINY = {"num_classes": 35, "grid": 16, "hidden": 32, "dropout": 0.0, "spatial_channels": 8}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    return build_from_scenes(iter([replace(house(f"h{i}")) for i in range(10)]), out, "test", workers=1, samples=8)


def test_search_over_half_thresholds_the_search_cost() -> None:
    footprints = np.zeros((2, 4, 4), bool)
    footprints[0, 0, 0] = True  # the best cell: cost 0
    footprints[1, 3, 3] = True  # the worst cell: cost 15/16
    y_pred = np.broadcast_to(np.arange(16, 0, -1, dtype=float).reshape(4, 4), (2, 4, 4))
    assert search_cost(footprints, y_pred).tolist() == [0.0, 15 / 16]
    assert search_over_half(footprints, y_pred).tolist() == [0.0, 1.0]


def test_search_maps_are_hedged_distributions(dataset) -> None:
    model = build_model("search", **TINY)
    assert isinstance(model, CECI)
    occupancy, search = model(BatchBuilder(dataset).build([0, 1]), with_search=True)
    assert occupancy.shape == search.shape == (4, 35, 16, 16)
    assert torch.allclose(search.sum(dim=(2, 3)), torch.ones(4, 35), atol=1e-5)
    # the broad map keeps every cell above hedge * min(broad) > 0: nothing is ruled out
    floor = float((torch.sigmoid(model.hedge_logit).min() * model.broad_maps().min()).detach())
    assert floor > 1e-4 and float(search.min().detach()) >= floor * 0.999


def test_search_loss_is_the_footprint_log_probability(dataset) -> None:
    batch = BatchBuilder(dataset).build([0, 1, 2])
    assert len(batch.hidden_room) > 0
    uniform = torch.full((batch.num_rooms, 35, 16, 16), 1 / 256)
    expected = -np.log(batch.hidden_masks.reshape(len(batch.hidden_room), -1).sum(1) / 256).mean()
    assert float(search_loss(uniform, batch)) == pytest.approx(expected, rel=1e-5)


def test_training_the_search_head_lowers_the_search_loss(dataset) -> None:
    torch.manual_seed(0)
    model = build_model("search", **TINY)
    batch = BatchBuilder(dataset).build(np.arange(8))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(20):
        _, search = model(batch, with_search=True)
        loss = search_loss(search, batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.8 * losses[0]


def test_report_has_search_over_half_and_a_per_class_table(dataset, tmp_path) -> None:
    config = TrainConfig(data=str(dataset.path), model="search", model_params=TINY, epochs=1, batch_size=8,
                         grid=16, classes=dataset.classes)  # fmt: skip
    train(config, tmp_path / "run", quiet=True)
    report = evaluate_predictor(load_run(tmp_path / "run"), dataset, "all")
    for method in ("model", "prior", "uniform"):
        stats = report["methods"][method]["search_over_half"]
        assert 0.0 <= stats["mean"] <= 1.0 and set(stats) == {"mean", "variance", "skewness", "kurtosis"}
        per_class = report["per_class"][method]
        assert sum(row["n"] for row in per_class.values()) == report["hidden_objects"]
        weighted = sum(row["search_cost"] * row["n"] for row in per_class.values()) / report["hidden_objects"]
        assert weighted == pytest.approx(report["methods"][method]["search_cost"]["mean"])
    assert "per class" in format_tables(report)


def _room() -> Room:
    return Room(id="r", bounds=Bounds((0.0, 0.0, 0.0), (4.0, 4.0, 2.5)), blind=(BlindNode("lamp", count=2),))


def test_candidates_are_the_ranked_search_list() -> None:
    occupancy = np.zeros((35, 16, 16), np.float32)
    search = np.random.default_rng(0).random((35, 16, 16)).astype(np.float32)
    search /= search.sum(axis=(1, 2), keepdims=True)
    lamp = 24
    placed = place_blind_nodes(_room(), occupancy, search=search)
    assert len(placed.blind) == 2
    lamp_size = half_size_prior(["lamp"], np.array([[4.0, 4.0]]), 16)  # the plan expects a lamp in a 4 m room
    plan = np.argsort(-plan_scores(search[lamp][None], size_prior=lamp_size)[0].ravel(), kind="stable")[:CANDIDATES]
    best_first = sorted(plan, key=lambda i: -search[lamp].ravel()[i])  # the plan's cells, best first
    for node in placed.blind:
        assert [c.cell for c in node.candidates] == [(int(i // 16), int(i % 16)) for i in best_first]
        assert [c.probability for c in node.candidates] == pytest.approx(search[lamp].ravel()[best_first].tolist())
        assert all(0 <= c.position[0] <= 4 and 0 <= c.position[1] <= 4 for c in node.candidates)
    # in a free room the first lamp stands where the expected distance under its map is least (no cell
    # centre less); the two instances take different cells
    px, py = np.meshgrid(*cell_centres(_room().bounds, 16))
    inside = np.ones((16, 16), bool)
    cost = expected_distance(np.stack([px.ravel(), py.ravel()], 1), search[lamp], inside, (px, py))
    assert placed.blind[0].position is not None
    first = expected_distance(np.array([placed.blind[0].position[:2]]), search[lamp], inside, (px, py))[0]
    assert first <= cost.min() + 1e-9
    assert placed.blind[0].cell != placed.blind[1].cell


def test_candidates_survive_the_scene_json(tmp_path) -> None:
    from beliefscene.core.scene import SceneGraph

    search = np.full((35, 16, 16), 1 / 256, np.float32)
    room = place_blind_nodes(_room(), np.zeros((35, 16, 16), np.float32), search=search)
    data = scene_to_dict(SceneGraph(id="b", rooms=(room,)))
    jsonschema.validate(data, scene_schema())
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    again = load_scene(path)
    assert again.rooms[0].blind[0].candidates == tuple(
        replace(c, probability=round(c.probability, 5), position=(round(x, 4), round(y, 4), round(z, 4)))
        for c in room.blind[0].candidates
        for x, y, z in [c.position]
    )


def _squares(side: int, grid: int = 16) -> np.ndarray:
    """Footprints ``[n, S, S]`` of a side x side square at every position of the grid."""
    out = []
    for r in range(grid - side + 1):
        for c in range(grid - side + 1):
            mask = np.zeros((grid, grid), bool)
            mask[r : r + side, c : c + side] = True
            out.append(mask)
    return np.array(out)


def test_a_plan_orders_a_quarter_of_the_cells_and_ties_the_rest() -> None:
    q = np.random.default_rng(1).random((3, 16, 16))
    scores = plan_scores(q)
    strict = int(np.ceil(STRICT_FRACTION * 256))
    for s in scores:
        ordered = np.sort(s.ravel())[::-1]
        assert ordered[:strict].tolist() == list(range(256, 256 - strict, -1))
        assert (ordered[strict:] == 0).all()


def test_a_plan_finds_large_objects_faster_than_a_random_search() -> None:
    footprints = _squares(4)
    plan = np.broadcast_to(plan_scores(np.ones((1, 16, 16)))[0], footprints.shape)
    uniform = np.ones(footprints.shape)
    assert search_cost(footprints, plan).mean() < 0.5 * search_cost(footprints, uniform).mean()
    # ranking by a smooth map sweeps one region first: far worse than random for the same objects
    rows, cols = np.mgrid[0:16, 0:16]
    sweep = np.broadcast_to(-((rows - 7.5) ** 2 + (cols - 7.5) ** 2), footprints.shape).astype(float)
    assert search_cost(footprints, sweep).mean() > search_cost(footprints, uniform).mean()


def test_a_wrong_distribution_never_costs_more_than_half_the_room_for_two_cell_objects() -> None:
    rows, cols = np.mgrid[0:16, 0:16]
    q = np.exp(-2.0 * np.hypot(rows, cols))  # sure it is in one corner
    footprints = _squares(2)
    plan = np.broadcast_to(plan_scores(q[None])[0], footprints.shape)
    assert search_over_half(footprints, plan).max() == 0.0
    peaked = np.broadcast_to(q, footprints.shape)  # ranking by q itself: the far corner costs most of the room
    assert search_over_half(footprints, peaked).mean() > 0.3


def test_the_size_prior_follows_the_class_and_the_room() -> None:
    prior = half_size_prior(["vase", "bed", "bed", "no such class"], np.array([[8, 8], [8, 8], [3, 3], [8, 8]]), 16)
    assert np.allclose(prior.sum(1), 1.0) and (prior > 0).all()  # hedged: every size stays possible
    assert prior[0].argmax() == 0  # a 20 cm vase in an 8 m room: one cell
    assert prior[1].argmax() == 1 or prior[1].argmax() == 2  # a 2 x 1.6 m bed covers 3-5 cells of 0.5 m
    assert prior[2].argmax() >= len(HALF_SIZES) - 2  # the same bed in a 3 m room: 9-10 cells of 19 cm
    assert np.allclose(plan_scores(np.ones((1, 16, 16)), size_prior=np.full((1, len(HALF_SIZES)), 1 / 6)),
                       plan_scores(np.ones((1, 16, 16))))  # fmt: skip


def test_a_size_prior_of_weight_zero_is_the_plan_without_one() -> None:
    from beliefscene.composition.plans import plan_pairs
    from beliefscene.core.labels import CLASSES

    search = np.random.default_rng(0).random((2, 35, 16, 16))
    rooms, classes = np.array([0, 1, 1]), np.array([3, 0, 7])
    extents = np.array([[4.0, 3.0], [8.0, 6.0]])
    flat = plan_pairs(search, rooms, classes, extents, CLASSES, size_prior_weight=0.0)
    assert np.array_equal(flat[rooms, classes], plan_scores(search[rooms, classes]).astype(np.float32))
    assert not np.array_equal(plan_pairs(search, rooms, classes, extents, CLASSES), flat)  # the default has one


def test_a_small_object_is_sought_where_the_map_is_high() -> None:
    rows, cols = np.mgrid[0:16, 0:16]
    q = np.exp(-0.5 * np.hypot(rows - 8, cols - 8))[None]  # the centre most likely, smoothly
    sized = half_size_prior(["vase"], np.array([[8.0, 8.0]]), 16)
    plans = {"sized": plan_scores(q, size_prior=sized)[0], "equal": plan_scores(q)[0]}
    footprints, weights = _squares(1), q[0].ravel() / q.sum()  # single-cell objects drawn from q
    cost = {name: float(search_cost(footprints, np.broadcast_to(plan, footprints.shape)) @ weights)
            for name, plan in plans.items()}  # fmt: skip
    assert cost["sized"] < cost["equal"]  # the plan that expects a small object finds it sooner


def test_train_defaults_to_the_shipped_architecture_and_records_its_sizes(dataset) -> None:
    from beliefscene.learning.models import SHIPPED_ARCHITECTURE, SIZES
    from beliefscene.learning.train import TrainConfig

    config = TrainConfig.for_model(dataset)
    assert config.model == SHIPPED_ARCHITECTURE == "search"
    assert config.model_params == {**SIZES["search"], "num_classes": 35, "grid": 16}
    assert config.search_weight == 0.1 and config.loss == "bce"
