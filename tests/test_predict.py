"""``beliefscene predict`` end to end on the field-test example with the shipped default model."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.labels import CLASSES, map_label
from beliefscene.core.scene import SceneGraph
from beliefscene.io import completion_file
from beliefscene.io.scene_json import load_scene, save_scene
from beliefscene.pipeline import complete as pipeline_complete

EXAMPLE = Path(__file__).resolve().parents[1] / "src" / "beliefscene" / "resources" / "field_test.json"


@pytest.fixture
def shipped_model() -> None:
    """The shipped default model (``predict`` loads it when ``--run`` is not given)."""
    from beliefscene.learning.run import shipped_model_dir

    assert (shipped_model_dir() / "config.json").is_file(), "the package ships a default model"


def _inside(scene: SceneGraph) -> bool:
    for room in scene.rooms:
        (x0, y0, z0), (x1, y1, z1) = room.bounds.min, room.bounds.max
        for b in room.blind:
            assert b.position is not None
            x, y, z = b.position
            if not (x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1):
                return False
    return True


def test_predict_writes_completed_scene_and_heatmaps(
    shipped_model: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "done" / "completed.json"
    assert main(["predict", str(EXAMPLE), "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["heatmaps"] == "completed.heatmaps.npz"
    completed = load_scene(out)
    assert all(b.position is not None and b.cell is not None and b.count == 1 for r in completed.rooms for b in r.blind)
    assert sum(len(r.blind) for r in completed.rooms) == 4 and _inside(completed)
    maps, room_ids, classes = completion_file.load_heatmaps(out.parent / data["heatmaps"])
    assert maps.shape == (3, len(CLASSES), 16, 16) and room_ids == tuple(r.id for r in completed.rooms)
    assert classes == CLASSES
    with np.load(out.parent / data["heatmaps"]) as raw:
        assert raw["heatmaps"].dtype == np.float16 and int(raw["grid"]) == 16
    text = capsys.readouterr().out
    assert "placed 4 blind nodes" in text and str(out) in text


def test_predict_figures_and_self_contained_html(shipped_model: None, tmp_path: Path) -> None:
    out, figures = tmp_path / "completed.json", tmp_path / "figs"
    assert main(["predict", str(EXAMPLE), "--out", str(out), "--figures", str(figures), "--propose", "never"]) == 0
    names = sorted(p.name for p in figures.iterdir())
    assert names == ["floorplan.png", "room_A_dining.png", "room_B_waiting.png", "room_C_kitchen.png", "scene3d.html"]
    html = (figures / "scene3d.html").read_text()
    assert '<script src="http' not in html and "<script src='http" not in html
    assert "Plotly" in html and len(html) > 1_000_000  # the library is embedded
    assert all((figures / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names if n.endswith(".png"))


@dataclass(frozen=True)
class _Ontology:
    rooms: tuple[str, ...] = ("kitchen", "dining_room", "lounge")
    classes: tuple[str, ...] = ("stove", "plant", "lamp", "sink")
    matrix: np.ndarray = field(
        default_factory=lambda: np.array([[0.95, 0.2, 0.1, 0.9], [0.0, 0.7, 0.4, 0.0], [0.0, 0.6, 0.8, 0.0]])
    )


def _plain_example(tmp_path: Path) -> Path:
    data = json.loads(EXAMPLE.read_text())
    for room in data["rooms"]:
        room.pop("blind")
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps(data))
    return plain


def test_predict_proposes_for_a_plain_scene_graph(
    shipped_model: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(pipeline_complete, "_default_ontology", _Ontology)
    plain, out = _plain_example(tmp_path), tmp_path / "completed.json"
    assert main(["predict", str(plain), "--out", str(out)]) == 0
    completed = load_scene(out)
    labels = {r.id: {b.label for b in r.blind} for r in completed.rooms}
    seen = {r.id: {map_label(o.label) for o in r.objects} for r in completed.rooms}
    assert {"stove", "chair"} <= labels["C_kitchen"] and "plant" in labels["A_dining"] and "lamp" in labels["B_waiting"]
    assert labels["C_kitchen"] - {"stove", "chair"} <= seen["C_kitchen"]  # else only one more of a seen set
    assert "chair" in labels["A_dining"]  # 2 dining tables, 5 of 8 chairs seen
    assert _inside(completed) and "proposed" in capsys.readouterr().out
    assert main(["predict", str(plain), "--out", str(out), "--propose", "never"]) == 0
    assert not any(r.blind for r in load_scene(out).rooms)


def test_predict_with_the_default_ontology(shipped_model: None, tmp_path: Path) -> None:
    out = tmp_path / "completed.json"
    assert main(["predict", str(_plain_example(tmp_path)), "--out", str(out)]) == 0
    completed = load_scene(out)
    assert any(r.blind for r in completed.rooms) and _inside(completed)


def test_predict_bad_scene_is_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["predict", str(bad), "--out", str(tmp_path / "x.json")]) == 2
    assert "bad.json" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_predict_on_the_real_matterport_house_with_objects_removed(shared_data: Path, tmp_path: Path) -> None:
    from beliefscene.core.hiding import blind
    from beliefscene.io.mp3d import load_house

    bsg, hidden = blind(load_house(shared_data / "mp3d" / "17DRP5sb8fy.house"), np.random.default_rng(0))
    scene_path, out = tmp_path / "house_bsg.json", tmp_path / "completed.json"
    save_scene(bsg, scene_path)
    assert main(["predict", str(scene_path), "--out", str(out)]) == 0
    completed = load_scene(out)
    placed = [b for room in completed.rooms for b in room.blind if b.position is not None]
    unplaced = sum(b.count for room in completed.rooms for b in room.blind if b.position is None)
    # a node with no admissible cell (composition.support) stays unplaced, with a warning: here a shelf in a
    # full kitchen and a cabinet in a bathroom whose free wall the placed towel and mirrors hold
    assert len(placed) + unplaced == sum(len(objects) for objects in hidden.values()) > 10 and unplaced <= 2
    kept = replace(completed, rooms=tuple(replace(r, blind=tuple(b for b in r.blind if b.position is not None))
                                          for r in completed.rooms))  # fmt: skip
    assert _inside(kept)


def test_bfloat16_prediction_stays_close_to_float32(shipped_model: None, tmp_path: Path) -> None:
    from beliefscene.learning.inference import load_run

    scene = load_scene(EXAMPLE)
    full = load_run(None).predict_scene(scene)
    half = load_run(None, bfloat16=True).predict_scene(scene)
    assert half.dtype == np.float32 and half.shape == full.shape
    assert 0 < np.abs(half - full).max() < 0.05  # bfloat16 keeps 8 bits of mantissa
    out = tmp_path / "bf16.json"
    assert main(["predict", str(EXAMPLE), "--out", str(out), "--bf16"]) == 0
    assert _inside(load_scene(out))


def test_predict_names_the_file_for_unknown_labels(shipped_model: None, tmp_path: Path) -> None:
    data = json.loads(EXAMPLE.read_text())
    data["rooms"][0]["objects"][0]["label"] = "flux capacitor"
    data["rooms"][0]["blind"][0]["label"] = "warp core"
    scene = tmp_path / "odd.json"
    scene.write_text(json.dumps(data))
    with pytest.warns(BeliefSceneWarning) as record:  # --strict-labels: no open vocabulary (tests/test_vocabulary.py)
        assert main(["predict", str(scene), "--out", str(tmp_path / "done.json"), "--strict-labels"]) == 0
    messages = [str(w.message) for w in record]
    assert any(m.startswith(str(scene)) and "flux capacitor (1)" in m for m in messages)
    assert any(m.startswith(str(scene)) and "'warp core' is not a known class" in m for m in messages)
    completed = load_scene(tmp_path / "done.json")
    assert [b.position for b in completed.rooms[0].blind if b.label == "warp core"] == [None]


def test_predict_says_why_nothing_is_placed(shipped_model: None, tmp_path: Path) -> None:
    objects = [("microwave", (1.7, 2.5, 1.5), (0.5, 0.3, 0.4)), ("oven", (1.7, 2.4, 0.5), (0.8, 0.7, 1.0)),
               ("sink", (3.0, 1.2, 0.8), (0.6, 0.8, 0.2)),
               ("refrigerator", (0.5, 2.4, 0.9), (0.9, 0.8, 1.8))]  # fmt: skip
    room = {"id": "r0", "type": "kitchen", "bounds": {"min": [0, 0, 0], "max": [3.5, 2.8, 2.4]},
            "objects": [{"id": f"o{i}", "label": label, "position": list(p), "size": list(s)}
                        for i, (label, p, s) in enumerate(objects)]}  # fmt: skip
    scene = tmp_path / "kitchen.json"  # a COCO labeller's full kitchen: nothing is missing
    scene.write_text(json.dumps({"format": "beliefscene.scene/1", "building": {"id": "k"}, "rooms": [room]}))
    out = tmp_path / "done.json"
    with pytest.warns(BeliefSceneWarning, match=r"no class is likely enough to propose \(P >= 0\.25\)"):
        assert main(["predict", str(scene), "--out", str(out)]) == 0
    assert out.is_file() and (tmp_path / "done.heatmaps.npz").is_file()  # the heatmaps are still written
    with pytest.warns(BeliefSceneWarning, match="no blind nodes and --propose never"):
        assert main(["predict", str(scene), "--out", str(out), "--propose", "never"]) == 0
