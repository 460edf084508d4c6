"""Fuzz harness (issue 9): generated scene JSON (valid-ish and broken), raw bytes, damaged ``.house`` files
and damaged dataset folders go through the real loaders and the CLI entry point in-process. Every outcome
must be success or ``BeliefSceneError`` (exit 2 with one ``error:`` line naming the file), never another
exception. Profiles: ``default`` (seconds, CI) and ``long`` (``--hypothesis-profile=long``, nightly)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("hypothesis")

from hypothesis import given
from hypothesis import strategies as st

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.data.dataset import build_from_scenes, load_dataset, summarise
from beliefscene.io.mp3d import load_house
from beliefscene.io.scene_json import load_scene
from scenes import house

TINY = Path(__file__).resolve().parent / "fixtures" / "tiny.house"
LABELS = ["bed", "lamp", "chair", "sofa", "tv", "potted plant", "flux capacitor", "", "wall"]

# ------------------------------------------------------------------------------------ strategies

numbers = st.one_of(
    st.floats(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.sampled_from([0, 1, -1, 1e5, 1e5 + 1, 1e20, 1e308, -1e308]),
)
junk: st.SearchStrategy[Any] = st.recursive(
    st.none() | st.booleans() | numbers | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)


def maybe(strategy: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """Mostly ``strategy``, sometimes anything at all."""
    return st.one_of(strategy, strategy, strategy, junk)


def vec(n: int) -> st.SearchStrategy[Any]:
    return maybe(st.lists(maybe(numbers), min_size=n, max_size=n))


def optional_fields(required: dict[str, Any], optional: dict[str, Any]) -> st.SearchStrategy[dict[str, Any]]:
    return st.fixed_dictionaries(
        {key: maybe(value) for key, value in required.items()},
        optional={key: maybe(value) for key, value in optional.items()},
    )


objects = optional_fields(
    {"id": st.text(max_size=4) | st.integers(), "label": st.sampled_from(LABELS), "position": vec(3)},
    {"size": vec(3), "yaw": numbers, "raw_label": st.text(max_size=6)},
)
candidates = optional_fields({"position": vec(3), "cell": vec(2), "probability": numbers}, {})
blind = optional_fields(
    {"label": st.sampled_from(LABELS)},
    {
        "count": st.integers(-2, 20_000),
        "probability": numbers,
        "position": vec(3),
        "cell": st.lists(st.integers(-3, 40), min_size=2, max_size=2),
        "candidates": st.lists(candidates, max_size=3),
    },
)
rooms = optional_fields(
    {"id": st.sampled_from(["r0", "r1", "r2"]), "bounds": optional_fields({"min": vec(3), "max": vec(3)}, {})},
    {
        "type": st.sampled_from(["bedroom", "kitchen", None, "spaceship"]),
        "level": st.integers(-(10**20), 10**20),
        "polygon": st.lists(vec(2), max_size=5),
        "objects": st.lists(objects, max_size=4),
        "blind": st.lists(blind, max_size=3),
    },
)
scenes = maybe(
    optional_fields(
        {"rooms": st.lists(rooms, max_size=4)},
        {
            "format": st.just("beliefscene.scene/1"),
            "building": optional_fields({}, {"id": st.text(max_size=4), "source": st.text(max_size=4)}),
            "edges": st.lists(st.lists(st.sampled_from(["r0", "r1", "r9"]), min_size=2, max_size=2), max_size=3),
        },
    )
)
good_rooms = st.builds(
    lambda x, y, w, d: {"id": "r0", "bounds": {"min": [x, y, 0], "max": [x + w, y + d, 2.5]}},
    st.floats(-1e5, 1e5 - 60), st.floats(-1e5, 1e5 - 60), st.floats(0.5, 50), st.floats(0.5, 50),
)  # fmt: skip


# ------------------------------------------------------------------------------------ outcomes


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Warnings recorded and dropped (the CLI turns BeliefSceneWarning on for itself)."""
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("ignore", BeliefSceneWarning)
        yield


@contextlib.contextmanager
def _folder() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="fuzz-") as name:
        yield Path(name)


def _cli(argv: list[str]) -> tuple[int, str]:
    """Run the CLI in-process; any exception other than the CLI's own handling fails the test."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()), _quiet():
        code = main(argv)
    return code, err.getvalue()


def _clean(code: int, err: str, path: Path) -> None:
    """Success, or exit 2 with exactly one ``error:`` line naming ``path``."""
    assert code in (0, 2), (code, err)
    if code == 2:
        errors = [line for line in err.splitlines() if line.startswith("error: ")]
        assert len(errors) == 1 and str(path) in errors[0], err
        assert "Traceback" not in err


def _strict_json(path: Path) -> Any:
    def refuse(name: str) -> None:
        raise AssertionError(f"bare {name} in {path}")

    return json.loads(path.read_text("utf-8"), parse_constant=refuse)


def _convert_round_trip(path: Path, folder: Path) -> None:
    out = folder / "out.json"
    code, err = _cli(["convert", str(path), "--out", str(out)])
    _clean(code, err, path)
    if code == 0:
        _strict_json(out)
        load_scene(out, Issues())  # what convert writes, load_scene reads back


def _load_cleanly(path: Path) -> None:
    with _quiet():
        try:
            load_scene(path, Issues())
        except BeliefSceneError as error:
            assert str(error).startswith(str(path))


# ------------------------------------------------------------------------------------ scene JSON


@given(scenes)
def test_generated_scene_json_is_loaded_or_refused_cleanly(document: Any) -> None:
    with _folder() as folder:
        path = folder / "scene.json"
        path.write_text(json.dumps(document))  # NaN and Infinity written as Python's json does
        _load_cleanly(path)
        _convert_round_trip(path, folder)


@given(good_rooms, st.lists(blind, max_size=3), st.lists(objects, max_size=3))
def test_plausible_rooms_with_odd_objects_and_blind_nodes(room: dict[str, Any], nodes: Any, things: Any) -> None:
    with _folder() as folder:
        path = folder / "scene.json"
        path.write_text(json.dumps({"rooms": [{**room, "objects": things, "blind": nodes}]}))
        _convert_round_trip(path, folder)


@given(st.binary(max_size=300) | st.builds(lambda s: s.encode("utf-16"), st.text(max_size=40)))
def test_arbitrary_bytes_as_scene_json(raw: bytes) -> None:
    with _folder() as folder:
        path = folder / "scene.json"
        path.write_bytes(raw)
        _load_cleanly(path)
        _convert_round_trip(path, folder)


@given(st.integers(1, 3000), st.sampled_from(["[", '{"a":', '[{"rooms":']))
def test_deep_nesting(depth: int, opener: str) -> None:
    with _folder() as folder:
        path = folder / "scene.json"
        closer = {"[": "]", '{"a":': "}", '[{"rooms":': "}]"}[opener]
        path.write_text(opener * depth + "1" + closer * depth)
        _convert_round_trip(path, folder)


# ------------------------------------------------------------------------------------ .house files

TINY_LINES = TINY.read_text().splitlines()
odd_tokens = ["0", "-1", "1.5", "nan", "inf", "1e308", "x", "#", "999999999999"]
tokens = st.sampled_from(odd_tokens) | st.text("0123456789.-e", max_size=6)
house_line = st.builds(
    lambda tag, rest: " ".join([tag, *rest]),
    st.sampled_from(["H", "L", "R", "S", "V", "C", "O", "P", "Z"]), st.lists(tokens, max_size=30),
)  # fmt: skip


@given(
    st.lists(st.tuples(st.integers(0, len(TINY_LINES) - 1), house_line), max_size=4),
    st.integers(1, len(TINY_LINES) + 1),
    st.integers(0, 40),
)
def test_damaged_house_files(edits: list[tuple[int, str]], keep: int, cut: int) -> None:
    lines = list(TINY_LINES)
    for index, line in edits:
        lines[index] = line
    text = "\n".join(lines[:keep])
    text = text[: max(0, len(text) - cut)]  # cut off mid-line too
    with _folder() as folder:
        path = folder / "fuzz.house"
        path.write_text(text)
        with _quiet():
            try:
                load_house(path, Issues())
            except BeliefSceneError as error:
                assert str(error).startswith(str(path))
        _convert_round_trip(path, folder)


# ------------------------------------------------------------------------------------ dataset folders


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fuzz-data") / "data"
    build_from_scenes(iter([house(f"h{i}") for i in range(3)]), out, "test", seed=1, workers=1, samples=2)
    return out


def _damage_meta(folder: Path, key: str, value: Any, drop: bool) -> None:
    meta = json.loads((folder / "meta.json").read_text())
    if drop:
        meta.pop(key, None)
    else:
        meta[key] = value
    (folder / "meta.json").write_text(json.dumps(meta))


def _bad_value(dtype: np.dtype[Any]) -> Any:
    """An out-of-range value of ``dtype``: -1, the largest unsigned value, NaN, or an odd string."""
    if dtype.kind == "i":
        return -1
    if dtype.kind == "u":
        return np.iinfo(dtype).max
    return np.nan if dtype.kind == "f" else "?"


def _damage_arrays(folder: Path, name: str, how: str, index: int) -> None:
    with np.load(folder / "arrays.npz") as data:
        arrays = {key: data[key] for key in data.files}
    values = arrays[name]
    if how == "drop":
        del arrays[name]
    elif how == "shorten":
        arrays[name] = values[: max(0, len(values) - 1 - index % 3)]
    elif how == "poke" and values.size:
        flat = values.reshape(-1).copy()
        flat[index % flat.size] = _bad_value(flat.dtype)
        arrays[name] = flat.reshape(values.shape)
    elif how == "float":
        arrays[name] = values.astype(np.float32) if values.dtype.kind in "iuf" else values
    np.savez_compressed(folder / "arrays.npz", **arrays)


meta_keys = st.sampled_from(["format", "grid", "classes", "room_types", "summary", "seed", "source"])
array_names = st.sampled_from(
    ["building_ids", "building_split", "building_room_start", "room_ids", "room_bounds", "room_counts",
     "room_object_start", "object_class", "object_footprint", "gt_room", "gt_class", "gt_values", "edges",
     "sample_building", "sample_hidden_start", "sample_hidden"]
)  # fmt: skip


@given(
    st.one_of(
        st.tuples(st.just("meta"), meta_keys, junk, st.booleans()),
        st.tuples(
            st.just("arrays"), array_names, st.sampled_from(["drop", "shorten", "poke", "float"]), st.integers(0, 99)
        ),
        st.tuples(st.just("truncate"), st.sampled_from(["meta.json", "arrays.npz"]), st.floats(0, 1), st.just(0)),
    )
)
def test_damaged_dataset_folders(pristine: Path, damage: tuple[str, str, Any, Any]) -> None:
    kind, target, how, extra = damage
    with _folder() as folder:
        data = Path(shutil.copytree(pristine, folder / "data"))
        if kind == "meta":
            _damage_meta(data, target, how, bool(extra))
        elif kind == "arrays":
            _damage_arrays(data, target, str(how), int(extra))
        else:
            raw = (data / target).read_bytes()
            (data / target).write_bytes(raw[: math.floor(len(raw) * float(how))])
        try:
            dataset = load_dataset(data)
        except BeliefSceneError as error:
            assert str(error).startswith(str(data))
        else:
            summarise(dataset)  # what loads must be usable
        code, err = _cli(["info", str(data), "--json"])
        _clean(code, err, data)
