"""One graph, one answer: ``beliefscene predict``, the Python API (``complete_dsg``) and ``live``'s message
path give the same predicted objects, open-vocabulary labels included."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import pytest

spark_dsg = pytest.importorskip("spark_dsg")

from beliefscene.cli.main import main  # noqa: E402
from beliefscene.io.dsg import load_graph  # noqa: E402
from beliefscene.io.dsg_writer import predicted_nodes, save_dsg  # noqa: E402
from beliefscene.learning.inference import load_run  # noqa: E402
from beliefscene.ontology.vocabulary import OpenVocabulary  # noqa: E402
from beliefscene.pipeline.complete import complete_dsg  # noqa: E402
from beliefscene.pipeline.live import LiveState, complete_message  # noqa: E402
from dsg_graphs import L, hydra_graph  # noqa: E402


def _graph_with_open_labels() -> Any:
    """The Hydra-style test graph whose labelspace holds a label the synonym table lacks ("armoire")."""
    graph = hydra_graph(rooms=3)
    graph.set_labelspace(spark_dsg.Labelspace({1: "armoire", 2: "couch", 3: "dishwasher"}), L.OBJECTS)
    return graph


def _summary(graph: Any) -> list[tuple[str, str, tuple[float, ...]]]:
    return sorted((n["room"], n["label"], tuple(round(v, 4) for v in n["position"])) for n in predicted_nodes(graph))


def test_cli_api_and_live_give_the_same_predictions(tmp_path: Path) -> None:
    if not OpenVocabulary().available:
        pytest.skip("the open vocabulary needs the embedding extra")
    graph = _graph_with_open_labels()
    scene_file = tmp_path / "graph.sparkdsg"
    save_dsg(graph, scene_file)
    predictor = load_run(None)

    assert main(["predict", str(scene_file), "--out", str(tmp_path / "done.sparkdsg")]) == 0
    from_cli = _summary(load_graph(tmp_path / "done.sparkdsg"))

    completed, completion = complete_dsg(load_graph(scene_file), predictor, name="graph", source=str(scene_file))
    from_api = _summary(completed)

    outcome = complete_message(load_graph(scene_file).to_binary(), predictor, LiveState(), "test")
    assert outcome is not None
    from_live = _summary(outcome.graph)

    assert from_cli, "the graph gets predicted objects"
    assert from_cli == from_api == from_live
    assert any("armoire" in line for line in completion.labels), "the label was mapped by meaning"


@pytest.mark.parametrize(
    "building",
    ["gibson3dsg/3DSceneGraph_Allensville.npz", "gibson3dsg/3DSceneGraph_Benevolence.npz",
     "gibson3dsg/3DSceneGraph_Collierville.npz", "mp3d/17DRP5sb8fy.house"],
)  # fmt: skip
def test_the_three_entry_points_agree_on_every_validation_building(
    shared_data: Path, tmp_path: Path, building: str
) -> None:
    """Issue 21's done-when: the CLI, the Python API and live's message path give identical predicted objects
    on the four real validation buildings (converted to spark_dsg as a Hydra user would)."""
    source = shared_data / building
    if not source.is_file():
        pytest.skip(f"{source} is not here")
    graph_file = tmp_path / "building.sparkdsg"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the real files' known problems (an object without a category, ...)
        assert main(["convert", str(source), "--out", str(graph_file)]) == 0
    predictor = load_run(None)
    assert main(["predict", str(graph_file), "--out", str(tmp_path / "done.sparkdsg")]) == 0
    from_cli = _summary(load_graph(tmp_path / "done.sparkdsg"))
    completed, _ = complete_dsg(load_graph(graph_file), predictor, name="building", source=str(graph_file))
    outcome = complete_message(load_graph(graph_file).to_binary(), predictor, LiveState(), "test")
    assert outcome is not None
    assert from_cli and from_cli == _summary(completed) == _summary(outcome.graph)
