import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.labels import CLASS_INDEX
from beliefscene.data.dataset import assign_splits, build_from_scenes, load_dataset
from beliefscene.io.scene_json import scene_to_dict
from beliefscene.learning.batch import BatchBuilder, batch_to_scene, sample_to_data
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


# ------------------------------------------------------------------------ damaged dataset folders (issue 9)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """One small dataset, copied by each damage test."""
    out = tmp_path_factory.mktemp("pristine") / "data"
    build_from_scenes(iter([house(f"h{i}") for i in range(4)]), out, "test", seed=1, workers=1, samples=2)
    return out


def _copy(pristine, tmp_path):
    return Path(shutil.copytree(pristine, tmp_path / "data"))


def _rewrite_meta(folder, change):
    meta = json.loads((folder / "meta.json").read_text())
    (folder / "meta.json").write_text(json.dumps(change(meta)))


def _rewrite_arrays(folder, change):
    with np.load(folder / "arrays.npz") as data:
        arrays = {key: data[key] for key in data.files}
    change(arrays)
    np.savez_compressed(folder / "arrays.npz", **arrays)


def _without(key):
    return lambda meta: {k: v for k, v in meta.items() if k != key}


def _with(key, value):
    return lambda meta: {**meta, key: value}


META_DAMAGE = {
    "empty": (lambda f: (f / "meta.json").write_text(""), r"meta\.json \(line 1\): not valid JSON"),
    "truncated": (lambda f: (f / "meta.json").write_text((f / "meta.json").read_text()[:50]), "not valid JSON"),
    "a list": (lambda f: (f / "meta.json").write_text("[1, 2]"), "meta.json must be a JSON object, not list"),
    "binary": (lambda f: (f / "meta.json").write_bytes(b"\x00\x01\x02"), "a binary file"),
    "no grid": (lambda f: _rewrite_meta(f, _without("grid")), "meta.json has no 'grid'"),
    "no classes": (lambda f: _rewrite_meta(f, _without("classes")), "meta.json has no 'classes'"),
    "grid a string": (lambda f: _rewrite_meta(f, _with("grid", "16")), "meta.json 'grid' is str"),
    "grid true": (lambda f: _rewrite_meta(f, _with("grid", True)), "meta.json 'grid' is bool"),
    "grid huge": (lambda f: _rewrite_meta(f, _with("grid", 10**9)), "grid is 1000000000, not between 2 and 1024"),
    "classes empty": (lambda f: _rewrite_meta(f, _with("classes", [])), "'classes' must be a non-empty list"),
    "classes numbers": (lambda f: _rewrite_meta(f, _with("classes", [1, 2])), "'classes' must be a non-empty list"),
    "other format": (lambda f: _rewrite_meta(f, _with("format", "x/9")), "unsupported dataset format 'x/9'"),
    "other grid": (lambda f: _rewrite_meta(f, _with("grid", 8)), "object_footprint has shape"),
}

ARRAY_DAMAGE = {
    "empty": (lambda f: (f / "arrays.npz").write_bytes(b""), r"arrays\.npz: damaged dataset: cannot read"),
    "truncated": (
        lambda f: (f / "arrays.npz").write_bytes((f / "arrays.npz").read_bytes()[:2000]),
        "damaged dataset: cannot read arrays.npz",
    ),
    "text": (lambda f: (f / "arrays.npz").write_text("not a zip"), "damaged dataset: cannot read arrays.npz"),
    "missing array": (lambda f: _rewrite_arrays(f, lambda a: a.pop("room_ids")), "arrays.npz lacks room_ids"),
    "short bounds": (
        lambda f: _rewrite_arrays(f, lambda a: a.update(room_bounds=a["room_bounds"][:-1])),
        r"room_bounds has shape \[\d+, 6\], the other arrays say",
    ),
    "bad offsets": (
        lambda f: _rewrite_arrays(f, lambda a: a.update(building_room_start=a["building_room_start"][::-1].copy())),
        "building_room_start is not a list of offsets",
    ),
    "class out of range": (
        lambda f: _rewrite_arrays(f, lambda a: a["object_class"].__setitem__(0, 99)),
        r"object_class holds an index outside \[0, 35\)",
    ),
    "float indices": (
        lambda f: _rewrite_arrays(f, lambda a: a.update(sample_hidden=a["sample_hidden"].astype(np.float32))),
        "sample_hidden holds float32, expected integers",
    ),
    "nan bounds": (
        lambda f: _rewrite_arrays(f, lambda a: a["room_bounds"].__setitem__((0, 0), np.nan)),
        "room_bounds holds NaN",
    ),
}


@pytest.mark.parametrize("damage", list(META_DAMAGE) + [f"arrays: {name}" for name in ARRAY_DAMAGE])
def test_a_damaged_dataset_is_one_error_naming_the_file(pristine, tmp_path, capsys, damage) -> None:
    folder = _copy(pristine, tmp_path)
    name = damage.removeprefix("arrays: ")
    hurt, problem = ARRAY_DAMAGE[name] if damage.startswith("arrays: ") else META_DAMAGE[name]
    hurt(folder)
    with pytest.raises(BeliefSceneError, match=problem) as caught:
        load_dataset(folder)
    assert str(caught.value).startswith(str(folder))
    assert main(["info", str(folder), "--json"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {folder}") and err.count("\n") == 1


def test_arrays_of_another_build_are_noticed(pristine, tmp_path, capsys) -> None:
    folder = _copy(pristine, tmp_path)
    other = tmp_path / "other"
    build_from_scenes(iter([house(f"h{i}") for i in range(6)]), other, "test", seed=1, workers=1, samples=2)
    shutil.copy(other / "arrays.npz", folder / "arrays.npz")  # generate stopped between the two files
    with pytest.raises(BeliefSceneError, match=r"meta\.json counts 4 buildings, arrays\.npz holds 6 .*two builds"):
        load_dataset(folder)


def test_the_pristine_copy_loads(pristine, tmp_path) -> None:
    assert load_dataset(_copy(pristine, tmp_path)).num_buildings == 4


def test_a_generate_stopped_while_writing_leaves_the_old_dataset_whole(pristine, tmp_path, monkeypatch) -> None:
    folder = _copy(pristine, tmp_path)
    before = {name: (folder / name).read_bytes() for name in ("meta.json", "arrays.npz")}

    def stopped(*args, **kwargs):  # arrays.npz is written, then the process dies before meta.json
        raise KeyboardInterrupt

    monkeypatch.setattr("beliefscene.data.dataset.atomic_write_json", stopped)
    with pytest.raises(KeyboardInterrupt):
        build_from_scenes(iter([house(f"h{i}") for i in range(6)]), folder, "test", seed=1, workers=1, samples=2)
    assert {name: (folder / name).read_bytes() for name in before} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder.name]  # no half-written folder left beside it
    assert load_dataset(folder).num_buildings == 4


def test_generate_replaces_a_dataset_but_not_a_folder_of_other_files(pristine, tmp_path, capsys) -> None:
    folder = _copy(pristine, tmp_path)
    assert main(["generate", "procedural", "--buildings", "3", "--out", str(folder), "--workers", "1"]) == 0
    assert load_dataset(folder).num_buildings == 3
    (folder / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["generate", "procedural", "--buildings", "3", "--out", str(folder), "--workers", "1"]) == 2
    assert "holds other files (notes.txt)" in capsys.readouterr().err
    assert (folder / "notes.txt").read_text() == "mine"
