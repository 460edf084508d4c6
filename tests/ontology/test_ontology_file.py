"""Ontology files: round trip, validation errors, alignment, the shipped default, the CLI export."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.commands import cli_ontology_export
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.labels import CLASSES
from beliefscene.ontology import NEUTRAL, Ontology, default_ontology, load_ontology, save_ontology


def _tiny() -> Ontology:
    matrix = np.array([[0.9, 0.1], [0.05, 0.8]])
    return Ontology(("bathroom", "kitchen"), ("toilet", "stove"), matrix, {"provider": "hand"})


def test_round_trip(tmp_path: Path) -> None:
    path = save_ontology(_tiny(), tmp_path / "sub" / "o.json")
    loaded = load_ontology(path)
    assert loaded.rooms == ("bathroom", "kitchen") and loaded.classes == ("toilet", "stove")
    np.testing.assert_allclose(loaded.matrix, _tiny().matrix)
    assert loaded.provenance == {"provider": "hand"}
    assert json.loads(path.read_text())["format"] == "beliefscene.ontology/1"


def _write(tmp_path: Path, **changes: object) -> Path:
    data: dict[str, object] = {"format": "beliefscene.ontology/1", "rooms": ["a", "b"], "classes": ["x"]}
    data["matrix"] = [[0.1], [0.2]]
    data.update(changes)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"format": "other/1"}, "'format'"),
        ({"rooms": ["a", "a"]}, "duplicate"),
        ({"classes": []}, "'classes'"),
        ({"matrix": [[0.1]]}, "2 rows"),
        ({"matrix": [[0.1, 0.2], [0.3, 0.4]]}, "row 0"),
        ({"matrix": [[1.5], [0.2]]}, "[0][0]"),
        ({"matrix": [["x"], [0.2]]}, "[0][0]"),
        ({"provenance": []}, "'provenance'"),
    ],
)
def test_validation_names_file_and_problem(tmp_path: Path, changes: dict[str, object], message: str) -> None:
    path = _write(tmp_path, **changes)
    with pytest.raises(BeliefSceneError) as info:
        load_ontology(path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_unreadable_and_missing_files(tmp_path: Path) -> None:
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(BeliefSceneError, match=r"x\.json"):
        load_ontology(tmp_path / "x.json")
    with pytest.raises(BeliefSceneError, match="no such ontology file"):
        load_ontology(tmp_path / "missing.json")


def test_aligned_reorders_and_fills_neutral() -> None:
    out = _tiny().aligned(("stove", "bed", "toilet"))
    np.testing.assert_allclose(out, [[0.1, NEUTRAL, 0.9], [0.8, NEUTRAL, 0.05]])


def test_matrix_is_checked_and_read_only() -> None:
    with pytest.raises(ValueError):
        Ontology(("a",), ("x",), np.array([[2.0]]))
    with pytest.raises(ValueError):
        _tiny().matrix[0, 0] = 0.5


def test_default_ontology_is_sensible() -> None:
    omega = default_ontology()
    assert omega.classes == CLASSES and omega.aligned(CLASSES).shape == (len(omega.rooms), len(CLASSES))
    assert {"provider", "model", "prompt", "created", "command"} <= set(omega.provenance)
    assert omega.value("bathroom", "toilet") > omega.value("kitchen", "toilet")
    assert omega.value("kitchen", "stove") > omega.value("bedroom", "stove")
    assert omega.value("bedroom", "bed") > omega.value("garage", "bed")


def test_cli_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o.json"
    assert cli_ontology_export(argparse.Namespace(out=str(out))) == 0
    assert load_ontology(out).rooms == default_ontology().rooms
    assert str(out) in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "problem"),
    [("[" * 200_000 + "]" * 200_000, "nested too deeply"), ('{"format": ' + "9" * 5000 + "}", "not valid JSON")],
)
def test_a_hostile_ontology_file_is_one_error(tmp_path: Path, text: str, problem: str) -> None:
    path = tmp_path / "hostile.json"
    path.write_text(text)
    with pytest.raises(BeliefSceneError, match=problem):
        load_ontology(path)
