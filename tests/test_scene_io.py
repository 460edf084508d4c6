"""Scene JSON that is not what it claims, and values the schema allows but the code cannot use (issue 9):
each ends in one line naming the file (``BeliefSceneError``, exit 2) or a warning, never a traceback."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues
from beliefscene.core.scene import BlindNode
from beliefscene.io.scene_json import (
    MAX_BLIND_COUNT,
    MAX_BLIND_PER_ROOM,
    MAX_COORDINATE_M,
    MAX_ROOMS,
    check_cells,
    load_scene,
    save_scene,
)

NAN, INF = float("nan"), float("inf")
DEEP = b"[" * 200 + b"]" * 200
"""Nested deeper than any scene needs, shallower than Python's recursion limit (jsonschema would recurse)."""


def _room(room_id: str = "r0", **extra: Any) -> dict[str, Any]:
    room: dict[str, Any] = {
        "id": room_id,
        "bounds": {"min": [0, 0, 0], "max": [4, 3, 2.5]},
        "objects": [{"id": "o1", "label": "bed", "position": [1, 1, 0.3], "size": [2, 1.6, 0.6]}],
    }
    room.update(extra)
    return room


def _scene(*rooms: dict[str, Any]) -> dict[str, Any]:
    return {"format": "beliefscene.scene/1", "building": {"id": "b", "source": "test"}, "rooms": list(rooms)}


def _write(tmp_path: Path, data: Any, name: str = "scene.json") -> Path:
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else json.dumps(data).encode())
    return path


def _convert(path: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["convert", str(path), "--out", str(out)])
    return code, capsys.readouterr().err


# ------------------------------------------------------------------------------ not a scene JSON file


@pytest.mark.parametrize(
    ("name", "content", "problem"),
    [
        ("binary", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00", "a binary file"),
        ("latin1", b'{"rooms": [], "x": "caf\xe9"}', "not UTF-8 text (byte 0xe9 at offset 23)"),
        ("utf16", json.dumps(_scene(_room())).encode("utf-16"), "UTF-16 or UTF-32 text"),
        ("utf16le", json.dumps(_scene(_room())).encode("utf-16-le"), "UTF-16 text without a byte order mark"),
        ("deep", b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
        ("deep_field", json.dumps(_scene(_room(extra="DEEP"))).encode().replace(b'"DEEP"', DEEP), "nested too deeply"),
        ("list", b"[1, 2, 3]", "scene JSON must be an object"),
        ("rooms_dict", json.dumps({"rooms": {"r0": {}}}).encode(), "(rooms): invalid scene JSON"),
        ("truncated", json.dumps(_scene(_room())).encode()[:40], "not valid JSON"),
        ("empty", b"", "not valid JSON"),
        ("huge_int", b'{"rooms": [], "n": ' + b"9" * 5000 + b"}", "not valid JSON"),
    ],
)
def test_a_file_that_is_not_scene_json_is_one_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, content: bytes, problem: str
) -> None:
    path = _write(tmp_path, content, f"{name}.json")
    with pytest.raises(BeliefSceneError, match=str(path)) as caught:
        load_scene(path)
    assert problem in str(caught.value)
    code, err = _convert(path, tmp_path / "out.json", capsys)
    assert code == 2 and err.startswith(f"error: {path}") and err.count("\n") == 1
    assert not (tmp_path / "out.json").exists()


def test_a_folder_given_as_scene_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "scene.json"
    folder.mkdir()
    with pytest.raises(BeliefSceneError, match=r"scene\.json: is a folder, expected a scene JSON file"):
        load_scene(folder)
    assert _convert(folder, tmp_path / "out.json", capsys)[0] == 2


def test_a_utf8_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = _write(tmp_path, b"\xef\xbb\xbf" + json.dumps(_scene(_room())).encode())
    assert load_scene(path).num_objects == 1


# ------------------------------------------------------------------------- NaN, infinity, huge values


def _loads_with_warning(path: Path, match: str) -> Any:
    issues = Issues()
    with pytest.warns(BeliefSceneWarning, match=match):
        scene = load_scene(path, issues)
    with pytest.raises(BeliefSceneError):
        load_scene(path, Issues(strict=True))
    return scene


@pytest.mark.parametrize("value", [NAN, INF, -INF])
def test_non_finite_yaw_drops_the_object(tmp_path: Path, value: float) -> None:
    obj = {"id": "o2", "label": "chair", "position": [2, 2, 0.4], "yaw": value}
    path = _write(tmp_path, _scene(_room(objects=[obj])))
    scene = _loads_with_warning(path, r"\(room r0, object o2\): object yaw is NaN or infinite")
    assert scene.num_objects == 0


@pytest.mark.parametrize("value", [NAN, -0.5, 1.5])
def test_bad_blind_probability_skips_the_blind_node(tmp_path: Path, value: float) -> None:
    path = _write(tmp_path, _scene(_room(blind=[{"label": "lamp", "probability": value}])))
    if value == value:  # finite values out of [0, 1] are schema errors
        with pytest.raises(BeliefSceneError, match=r"\(rooms/0/blind/0/probability\): invalid scene JSON"):
            load_scene(path)
        return
    scene = _loads_with_warning(path, r"\(room r0, blind node lamp\): blind node probability is NaN")
    assert scene.rooms[0].blind == ()


@pytest.mark.parametrize("position", [[NAN, 1, 1], [1, INF, 1]])
def test_non_finite_blind_position_skips_the_blind_node(tmp_path: Path, position: list[float]) -> None:
    path = _write(tmp_path, _scene(_room(blind=[{"label": "lamp", "position": position}])))
    scene = _loads_with_warning(path, r"blind node position is NaN or infinite; skipped")
    assert scene.rooms[0].blind == ()


@pytest.mark.parametrize("position", [[100, 1, 1], [1e20, 1, 1], [-1e308, 2, 1]])
def test_blind_position_outside_its_room_is_placed_anew(tmp_path: Path, position: list[float]) -> None:
    blind = [{"label": "lamp", "position": position, "cell": [3, 3]}]
    path = _write(tmp_path, _scene(_room(blind=blind)))
    scene = _loads_with_warning(path, r"\(room r0, blind node lamp\): blind node position .* lies outside its room")
    assert scene.rooms[0].blind == (BlindNode("lamp"),)


def test_non_finite_polygon_is_dropped(tmp_path: Path) -> None:
    path = _write(tmp_path, _scene(_room(polygon=[[0, 0], [NAN, 0], [4, 3]])))
    scene = _loads_with_warning(path, r"\(room r0\): room polygon has a NaN, infinite or out-of-range")
    assert scene.rooms[0].polygon is None and scene.num_objects == 1


@pytest.mark.parametrize("corner", [[1e6, 3, 2.5], [1e20, 3, 2.5], [1e308, 3, 2.5], [10**400, 3, 2.5]])
def test_room_bounds_beyond_the_limit_are_rejected(tmp_path: Path, corner: list[float]) -> None:
    big = _room("big", bounds={"min": [0, 0, 0], "max": corner})
    path = _write(tmp_path, _scene(_room(), big))
    scene = _loads_with_warning(path, r"\(room big\): room bounds (beyond \+-100000 m|are NaN or infinite)")
    assert [room.id for room in scene.rooms] == ["r0"]


def test_object_coordinates_beyond_the_limit_are_rejected(tmp_path: Path) -> None:
    wide = {"id": "o9", "label": "rug", "position": [1, 1, 0], "size": [2 * MAX_COORDINATE_M, 1, 0.01]}
    path = _write(tmp_path, _scene(_room(objects=[wide])))
    scene = _loads_with_warning(path, r"\(room r0, object o9\): object position or size beyond \+-100000 m")
    assert scene.num_objects == 0


def test_the_largest_room_accepted_is_written_back(tmp_path: Path) -> None:
    room = _room(bounds={"min": [-MAX_COORDINATE_M] * 3, "max": [MAX_COORDINATE_M] * 3})
    scene = load_scene(_write(tmp_path, _scene(room)), Issues(strict=True))
    save_scene(scene, tmp_path / "out.json")
    assert load_scene(tmp_path / "out.json") == scene


# ------------------------------------------------------------------------------ ids, cells, counts


def test_duplicate_room_ids_keep_the_first(tmp_path: Path) -> None:
    second = _room(objects=[{"id": "o5", "label": "lamp", "position": [3, 2, 1]}])
    path = _write(tmp_path, _scene(_room(), second))
    scene = _loads_with_warning(path, r"\(room r0\): room id 'r0' appears more than once; the repeat is skipped")
    assert len(scene.rooms) == 1 and scene.rooms[0].objects[0].id == "o1"


@pytest.mark.parametrize("cell", [[-1, 0], [0, 5000]])
def test_a_cell_outside_any_grid_is_dropped(tmp_path: Path, cell: list[int]) -> None:
    blind = [{"label": "lamp", "position": [1, 1, 1], "cell": cell}]
    scene = _loads_with_warning(_write(tmp_path, _scene(_room(blind=blind))), r"blind node cell .* cell dropped")
    assert scene.rooms[0].blind[0].cell is None and scene.rooms[0].blind[0].position == (1, 1, 1)


def test_a_cell_outside_the_models_grid_is_one_error(tmp_path: Path) -> None:
    blind = [{"label": "lamp", "position": [1, 1, 1], "cell": [20, 3]}]
    path = _write(tmp_path, _scene(_room(blind=blind)))
    scene = load_scene(path, Issues(strict=True))
    check_cells(scene, 32)
    with pytest.raises(BeliefSceneError, match=rf"{path} \(room r0, blind node lamp\): .* outside the model's 16 x 16"):
        check_cells(scene, 16)


def test_a_huge_blind_count_is_capped(tmp_path: Path) -> None:
    path = _write(tmp_path, _scene(_room(blind=[{"label": "lamp", "count": 10_000}])))
    scene = _loads_with_warning(path, rf"blind node count 10000 is over the limit of {MAX_BLIND_COUNT}; capped")
    assert scene.rooms[0].blind[0].count == MAX_BLIND_COUNT


def test_the_blind_instances_of_a_room_are_capped(tmp_path: Path) -> None:
    blind = [{"label": label, "count": 90} for label in ("lamp", "chair", "plant", "table")]
    path = _write(tmp_path, _scene(_room(blind=blind)))
    scene = _loads_with_warning(path, rf"more than {MAX_BLIND_PER_ROOM} instances in one room")
    assert [b.count for b in scene.rooms[0].blind] == [90, 90, 76]


def test_too_many_rooms_is_one_error(tmp_path: Path) -> None:
    rooms = [_room(f"r{i}") for i in range(MAX_ROOMS + 1)]
    with pytest.raises(BeliefSceneError, match=rf"{MAX_ROOMS + 1} rooms: more than the limit of {MAX_ROOMS}"):
        load_scene(_write(tmp_path, _scene(*rooms)))


# ------------------------------------------------------------------------------------------- output


def test_output_never_holds_nan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    nan_everywhere = _room(
        objects=[{"id": "o1", "label": "bed", "position": [1, 1, 0.3], "yaw": NAN}],
        blind=[{"label": "lamp", "probability": NAN}, {"label": "tv", "position": [INF, 0, 0]}],
        polygon=[[0, 0], [4, NAN], [4, 3]],
    )
    path = _write(tmp_path, _scene(_room("r1"), nan_everywhere))
    code, _err = _convert(path, tmp_path / "out.json", capsys)
    text = (tmp_path / "out.json").read_text()
    assert code == 0 and "NaN" not in text and "Infinity" not in text
    json.loads(text, parse_constant=lambda name: pytest.fail(f"bare {name} in the output"))


def test_writing_nan_is_one_error(tmp_path: Path) -> None:
    scene = load_scene(_write(tmp_path, _scene(_room())))
    from dataclasses import replace

    broken = replace(scene, rooms=(replace(scene.rooms[0], blind=(BlindNode("lamp", probability=NAN),)),))
    with pytest.raises(BeliefSceneError, match=r"out\.json: cannot write: the data holds NaN"):
        save_scene(broken, tmp_path / "out.json")
    assert not (tmp_path / "out.json").exists()
