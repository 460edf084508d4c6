"""The package as a user gets it: a built wheel, installed away from the checkout, finds its data and runs.

The wheel is built from a copy of ``pyproject.toml``, ``README.md`` and ``src/`` (so no stale ``build/``
of the checkout leaks into it), installed with ``pip install --no-deps --target`` (the dependencies
come from the running interpreter's environment), and run from a folder outside the checkout with
only the install on ``PYTHONPATH``: the demo's first step (a few procedural buildings), the shipped
model and field-test scene, and one ``beliefscene search`` through the installed console script.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

DEMO_STEP = """
import json, sys
import beliefscene
from beliefscene.cli.demo import DEMO_SEED, field_test_scene
from beliefscene.data.dataset import build_procedural
from beliefscene.learning.inference import load_run

dataset = build_procedural(2, "data", seed=DEMO_SEED, samples=1)
print(json.dumps({
    "file": beliefscene.__file__,
    "buildings": dataset.meta["summary"]["buildings"],
    "field_test_rooms": len(field_test_scene().rooms),
    "model": load_run(None).config["model"],
}))
"""


def _run(command: list[str], cwd: Path, env: dict[str, str]) -> str:
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{command[:3]} failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding the package installed from a freshly built wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    source = tmp / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    shutil.copytree(ROOT / "src", source / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    env = {**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1", "PIP_NO_INDEX": "1"}
    env.pop("PYTHONPATH", None)
    pip = [sys.executable, "-m", "pip", "-q"]
    _run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"), str(source)], tmp, env)
    (wheel,) = (tmp / "dist").glob("beliefscene-*.whl")
    _run([*pip, "install", "--no-deps", "--target", str(tmp / "site"), str(wheel)], tmp, env)
    return tmp / "site"


def _user_env(site: Path) -> dict[str, str]:
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    return {**env, "PYTHONPATH": str(site), "MPLBACKEND": "Agg"}


def test_the_installed_wheel_runs_the_demos_first_step_and_finds_its_data(installed: Path, tmp_path: Path) -> None:
    out = _run([sys.executable, "-c", DEMO_STEP], tmp_path, _user_env(installed))
    facts = json.loads(out.strip().splitlines()[-1])
    assert Path(facts["file"]).resolve().is_relative_to(installed.resolve()), facts["file"]
    assert facts["buildings"] == 2 and (tmp_path / "data" / "meta.json").is_file()
    assert facts["field_test_rooms"] == 3 and facts["model"] == "search"


def test_the_installed_console_script_plans_a_search(installed: Path, tmp_path: Path) -> None:
    scene = installed / "beliefscene" / "resources" / "field_test.json"
    command = [str(installed / "bin" / "beliefscene"), "search", str(scene), "--target", "plant", "--out", "plan.json"]
    out = _run(command, tmp_path, _user_env(installed))
    plan = json.loads((tmp_path / "plan.json").read_text("utf-8"))
    assert "visit order" in out and plan["format"] == "beliefscene.plan/1" and plan["class"] == "plant"
    assert {room["id"] for room in plan["rooms"]} == {"A_dining", "B_waiting", "C_kitchen"}
