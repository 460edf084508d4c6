"""Buildings at scale and generated buildings through the CLI (issue 32 items 1, 3 and 7).

Hypothesis generates buildings (rooms on a grid or scattered, some degenerate; objects; room-room edges,
some naming unknown rooms; a Gibson ``building.yaml`` navigation map with door cells and stairs, some
malformed) and runs ``search`` and ``predict`` through the CLI entry point in-process: every outcome is a
plan (exit 0) or exit 2 with one ``error:`` line, never a traceback. The ``default`` profile draws up to 8
rooms; ``HYPOTHESIS_PROFILE=long`` (or ``--hypothesis-profile=long``) up to ``LONG_MAX_ROOMS`` and checks
each run's peak memory (``tracemalloc``) against ``LONG_PEAK_BYTES``.
"""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
import tracemalloc
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("hypothesis")

from hypothesis import given, settings
from hypothesis import strategies as st

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.io.scene_json import MAX_CANDIDATES, MAX_EDGES, MAX_POLYGON_VERTICES, MAX_ROOMS

LONG = settings.get_current_profile_name() == "long"
LONG_MAX_ROOMS = 600
LONG_PEAK_BYTES = 1 << 30
"""Python-allocated peak (``tracemalloc``: NumPy's and Python's allocations, not torch's) of one run."""
MAX_GENERATED_ROOMS = LONG_MAX_ROOMS if LONG else 8
LABELS = ["bed", "chair", "table", "sofa", "towel", "sink", "lamp", "potted plant", "flux capacitor", ""]
TARGETS = ["towel", "bed", "mug", "flux capacitor", "other"]


@contextlib.contextmanager
def _folder() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="scale-") as name:
        yield Path(name)


def _cli(argv: list[str]) -> tuple[int, str, int]:
    """Exit code, stderr and (long profile only: it slows Python down) the Python-allocated peak (bytes)
    of the CLI run in-process."""
    err = io.StringIO()
    if LONG:
        tracemalloc.start()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore", BeliefSceneWarning)
            code = main(argv)
        peak = tracemalloc.get_traced_memory()[1] if LONG else 0
    finally:
        tracemalloc.stop()
    return code, err.getvalue(), peak


def _clean(code: int, err: str, out: Path) -> None:
    """A written output (exit 0), or exit 2 with exactly one ``error:`` line; never a traceback."""
    assert "Traceback" not in err, err
    assert code in (0, 2), (code, err)
    if code == 0:
        assert out.is_file(), err
        json.loads(out.read_text())
    else:
        assert len([line for line in err.splitlines() if line.startswith("error: ")]) == 1, err


# ------------------------------------------------------------------------------------ strategies


@st.composite
def buildings(draw: st.DrawFn) -> dict[str, Any]:
    """Scene JSON of a building: rooms of 1-6 m (on a grid, touching, or scattered; some thin or of zero
    area), 0-4 objects each, and edges (mostly between neighbours, some to rooms that do not exist)."""
    count = draw(st.integers(1, MAX_GENERATED_ROOMS))
    columns = draw(st.integers(1, max(1, count)))
    gridded = draw(st.booleans())
    rooms = []
    for i in range(count):
        w, d = draw(st.sampled_from([4.0, 4.0, 1.0, 6.0, 0.3, 0.0])), draw(st.sampled_from([4.0, 3.0, 0.5]))
        if gridded:
            x, y = (i % columns) * 4.0, (i // columns) * 4.0
        else:
            x, y = draw(st.floats(-50, 50)), draw(st.floats(-50, 50))
        z = draw(st.sampled_from([0.0, 0.0, 3.0]))
        objects = [
            {"id": f"o{i}_{k}", "label": draw(st.sampled_from(LABELS)),
             "position": [x + draw(st.floats(0, max(w, 0.01))), y + draw(st.floats(0, d)), z + 0.4]}
            for k in range(draw(st.integers(0, 4 if count < 50 else 2)))
        ]  # fmt: skip
        rooms.append({"id": f"r{i}", "bounds": {"min": [x, y, z], "max": [x + w, y + d, z + 2.5]}, "objects": objects})
    pairs = st.tuples(st.integers(0, count), st.integers(0, count))
    edges = [[f"r{a}", f"r{b}"] for a, b in draw(st.lists(pairs, max_size=min(3 * count, 400)))]
    return {"format": "beliefscene.scene/1", "building": {"id": "generated"}, "rooms": rooms, "edges": edges}


@st.composite
def navigation_maps(draw: st.DrawFn, scene: dict[str, Any]) -> dict[str, Any]:
    """A Gibson ``building.yaml`` (as JSON, which YAML reads) for ``scene``: one or two floors, rooms linked
    at random, door cells near or far, stairs sometimes; sometimes a malformed field."""
    ids = [room["id"][1:] for room in scene["rooms"]] + ["ghost"]  # the map names room r7 as 7
    floors: dict[str, Any] = {}
    for f in range(draw(st.integers(1, 2))):
        rooms: dict[str, Any] = {}
        for room_id in ids[f::2] if f else ids:
            linked = draw(st.lists(st.sampled_from(ids), max_size=3))
            doors = {other: [[draw(st.integers(-5, 200)), draw(st.integers(-5, 200))]] for other in linked[:1]}
            rooms[room_id] = {"connected_room_ids": linked, "door_grids": doors}
        floor: dict[str, Any] = {"grid_map_origin": [0.0, 0.0], "grid_map_resolution": [0.1, 0.1],
                                 "ground_z": 3.0 * f, "rooms": rooms}  # fmt: skip
        if draw(st.booleans()):
            way = "up" if f == 0 else "down"
            floor |= {f"{way}_stairs_portal": [10, 10], f"{way}_stairs_id": draw(st.sampled_from(ids)),
                      f"{way}_stairs_cost": draw(st.sampled_from([3.0, -1.0, "far"]))}  # fmt: skip
        floors[str(f)] = floor
    if draw(st.integers(0, 5)) == 0:
        floors["0"]["grid_map_resolution"] = draw(st.sampled_from([[0, 0], "x", [1.0]]))
    return {"floors": floors}


# ------------------------------------------------------------------------------------ tests


@settings(max_examples=settings().max_examples if LONG else 6)
@given(scene=buildings(), target=st.sampled_from(TARGETS), data=st.data())
def test_generated_buildings_are_searched_or_refused_cleanly(scene: dict[str, Any], target: str, data: Any) -> None:
    with _folder() as folder:
        path, out = folder / "building.json", folder / "plan.json"
        path.write_text(json.dumps(scene))
        argv = ["search", str(path), "--target", target, "--out", str(out)]
        if data.draw(st.booleans(), label="navigation map"):
            (folder / "building.yaml").write_text(json.dumps(data.draw(navigation_maps(scene))))
            argv += ["--connectivity", str(folder / "building.yaml")]
        code, err, peak = _cli(argv)
        _clean(code, err, out)
        if LONG:
            assert peak < LONG_PEAK_BYTES, (peak, len(scene["rooms"]))


@settings(max_examples=settings().max_examples if LONG else 3)
@given(scene=buildings())
def test_generated_buildings_are_predicted_or_refused_cleanly(scene: dict[str, Any]) -> None:
    with _folder() as folder:
        path, out = folder / "building.json", folder / "done.json"
        path.write_text(json.dumps(scene))
        code, err, peak = _cli(["predict", str(path), "--out", str(out)])
        _clean(code, err, out)
        if LONG:
            assert peak < LONG_PEAK_BYTES, (peak, len(scene["rooms"]))


def _room(i: int, **extra: Any) -> dict[str, Any]:
    return {"id": f"r{i}", "bounds": {"min": [4.0 * i, 0, 0], "max": [4.0 * i + 4, 4, 2.5]}, **extra}


def _oversized(kind: str) -> tuple[dict[str, Any], str]:
    """A building one past a size limit, and the limit's words in the error."""
    rooms = [_room(0), _room(1)]
    if kind == "rooms":
        return {"rooms": [_room(i) for i in range(MAX_ROOMS + 1)]}, f"more than the limit of {MAX_ROOMS}"
    if kind == "edges":
        edges = [["r0", "r1"]] * (MAX_EDGES + 1)
        return {"rooms": rooms, "edges": edges}, f"{MAX_EDGES + 1} edges: more than the limit of {MAX_EDGES}"
    if kind == "candidates":
        candidate = {"position": [1, 1, 0], "cell": [0, 0], "probability": 0.5}
        blind = {"label": "towel", "candidates": [candidate] * (MAX_CANDIDATES + 1)}
        return {"rooms": [_room(0, blind=[blind])]}, f"more than the limit of {MAX_CANDIDATES}"
    polygon = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]] * (MAX_POLYGON_VERTICES // 3 + 1)
    return {"rooms": [_room(0, polygon=polygon)]}, f"more than the limit of {MAX_POLYGON_VERTICES}"


@pytest.mark.parametrize(
    ("kind", "command"), [("rooms", "search"), ("edges", "predict"), ("candidates", "search"), ("polygon", "predict")]
)
def test_a_building_past_a_size_limit_is_one_error_naming_the_limit(kind: str, command: str, tmp_path: Path) -> None:
    scene, words = _oversized(kind)
    path, out = tmp_path / "big.json", tmp_path / "out.json"
    path.write_text(json.dumps({"format": "beliefscene.scene/1", **scene}))
    argv = [command, str(path), "--out", str(out)] + (["--target", "towel"] if command == "search" else [])
    code, err, _peak = _cli(argv)
    assert code == 2 and not out.exists()
    errors = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and words in errors[0] and str(path) in errors[0], err
    assert "Traceback" not in err
