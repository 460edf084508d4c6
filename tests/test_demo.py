"""End-to-end smoke test on the CPU: the main job with the shipped model on a few buildings."""

import json

from beliefscene.cli.demo import run_demo
from beliefscene.io.scene_json import load_scene


def test_demo_runs_end_to_end(tmp_path, capsys) -> None:
    summary = run_demo(tmp_path / "demo", buildings=12)
    report = json.loads((tmp_path / "demo" / "report.json").read_text())
    assert set(report["methods"]) == {"model", "prior", "uniform", "prior-planned", "uniform-planned"}
    assert report["samples"] > 0 and report["best_baseline"]["name"] in report["methods"]
    completed = load_scene(tmp_path / "demo" / "example_completed.json")
    placed = [b for room in completed.rooms for b in room.blind]
    assert placed and all(b.position is not None for b in placed)
    for room in completed.rooms:
        for blind in room.blind:
            assert blind.position is not None
            assert room.bounds.contains_xy(blind.position[0], blind.position[1])
    written = summary["written"]
    assert any(p.endswith("floorplan.png") for p in written) and any(p.endswith("scene3d.html") for p in written)
    out = capsys.readouterr().out
    assert "done in" in out and "towel: first " in out and "found with P 0.9 within" in out
    plan = json.loads((tmp_path / "demo" / "search" / "example_plan.json").read_text())
    assert plan["format"] == "beliefscene.plan/1" and plan["legs"] and plan["rooms"][0]["type"]
    assert any(p.endswith("example_plan.png") for p in written)
