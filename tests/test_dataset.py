import json
from dataclasses import replace

import numpy as np
import pytest

from beliefscene.cli import main
from beliefscene.dataset import assign_splits, build_from_scenes, load_dataset
from beliefscene.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.graph import BatchBuilder, batch_to_scene, sample_to_data
from beliefscene.labels import CLASS_INDEX
from beliefscene.scene_io import scene_to_dict
from scenes import house


@pytest.fixture
def dataset(tmp_path):
    scenes = [replace(house(f"h{i}")) for i in range(10)]
    return build_from_scenes(iter(scenes), tmp_path / "data", "test", seed=1, workers=1, samples=3)


def test_splits_are_by_building_and_roughly_80_10_10() -> None:
    split = assign_splits(200, seed=0)
    assert np.bincount(split).tolist() == [160, 20, 20]
    assert not np.array_equal(split, assign_splits(200, seed=1))


def test_round_trip_and_summary(dataset) -> None:
    loaded = load_dataset(dataset.path)
    assert loaded.num_buildings == 10 and loaded.num_samples == 30
    summary = loaded.meta["summary"]
    assert summary["samples"] == 60 and summary["grid"] == 16 and len(summary["classes"]) == 35
    assert sum(summary["splits"].values()) == 60


def test_inputs_hide_objects_but_counts_keep_them(dataset) -> None:
    batch = BatchBuilder(dataset).build([0])
    assert len(batch.hidden_class) >= 1
    for room, cls in zip(batch.hidden_room, batch.hidden_class, strict=False):
        assert batch.counts[room, cls] >= 1  # O'' = O
    observed = (batch.inputs.sum((2, 3)) > 0).float()
    assert (observed <= (batch.counts > 0).float()).all()
    # the target is the augmented average: strictly positive wherever an object lies
    bed = CLASS_INDEX["bed"]
    assert 0.7 < float(batch.targets[0, bed].max()) <= 0.81


def test_a_hidden_object_is_absent_from_the_input_when_it_is_the_only_one(dataset) -> None:
    builder = BatchBuilder(dataset)
    for sample in range(dataset.num_samples):
        batch = builder.build([sample])
        for room, cls, mask in zip(batch.hidden_room, batch.hidden_class, batch.hidden_masks, strict=False):
            if batch.counts[room, cls] == 1:
                assert float(batch.inputs[room, cls][mask].sum()) == 0.0


def test_pyg_data_and_inverse(dataset) -> None:
    data = sample_to_data(dataset, 0)
    assert data.x.shape == (3, 35 * 256 + 35) and int(data.room_mask.sum()) == 2
    assert data.edge_index.shape[1] == 6  # 2 room<->building pairs + 1 adjacency, both directions
    scene = batch_to_scene(dataset, BatchBuilder(dataset).build([0]))
    assert [r.id for r in scene.rooms] == ["r0", "r1"] and scene.edges == (("r0", "r1"),)
    assert scene.rooms[0].type == "bedroom"
    assert sum(b.count for r in scene.rooms for b in r.blind) == len(BatchBuilder(dataset).build([0]).hidden_class)


def test_info_cli_prints_the_contract(dataset, capsys) -> None:
    assert main(["info", str(dataset.path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    for key in ("buildings", "rooms", "samples", "grid", "classes", "splits"):
        assert key in info


def test_loading_a_non_dataset_is_one_clear_error(tmp_path, capsys) -> None:
    with pytest.raises(BeliefSceneError, match="not a beliefscene dataset"):
        load_dataset(tmp_path)
    assert main(["info", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err


def _only_unknown(room):
    """The room with every object relabelled to a label outside the classes."""
    return replace(room, objects=tuple(replace(o, label="teddy bear") for o in room.objects))


def test_rooms_with_only_unknown_labels_stay_in_the_dataset(tmp_path) -> None:
    scene = house("h0")
    scene = replace(scene, rooms=(_only_unknown(scene.rooms[0]), scene.rooms[1]))
    dataset = build_from_scenes(iter([scene]), tmp_path / "d", "test", workers=1)
    assert len(dataset.arrays["room_ids"]) == 2
    first = dataset.building_rooms(0)[0]
    assert dataset.arrays["room_counts"][first].sum() == 0
    batch = BatchBuilder(dataset).build(np.arange(dataset.num_samples))
    assert batch.num_rooms == 2 * dataset.num_samples


def test_a_building_without_known_objects_is_skipped_and_counted(tmp_path, capsys) -> None:
    empty = house("unknown")
    empty = replace(empty, rooms=tuple(_only_unknown(r) for r in empty.rooms))
    for i, scene in enumerate([empty, house("h1")]):
        (tmp_path / f"s{i}.json").write_text(json.dumps(scene_to_dict(scene)))
    with pytest.warns(BeliefSceneWarning, match="no object of building 'unknown' has a known class"):
        assert main(["generate", "scenes", str(tmp_path / "s0.json"), str(tmp_path / "s1.json"),
                     "--out", str(tmp_path / "d")]) == 0  # fmt: skip
    assert "skipped 1 x building without a known object" in capsys.readouterr().out
    assert load_dataset(tmp_path / "d").num_buildings == 1
    with pytest.warns(BeliefSceneWarning):
        assert main(["generate", "scenes", str(tmp_path / "s0.json"), "--out", str(tmp_path / "e")]) == 2
