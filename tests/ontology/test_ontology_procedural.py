"""The procedural provider: Omega from the generator's furnishing rules, built offline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.ontology import NEUTRAL, QueryCache, build_ontology, load_ontology
from beliefscene.ontology.annotations import UNKNOWN
from beliefscene.ontology.ensemble import DEFAULT_WEIGHTS
from beliefscene.ontology.procedural import ProceduralProvider, presence_table


def test_presence_shares_follow_the_rules() -> None:
    table = presence_table(60, 5)
    assert {"bedroom", "bathroom", "kitchen", "hallway"} <= set(table)
    assert all(((row >= 0) & (row <= 1)).all() for row in table.values())
    provider = ProceduralProvider(60, 5)
    bed, toilet = provider.score("bedroom", ["bed", "toilet"])
    assert bed > 0.9 and toilet < 0.05
    assert provider.score("tv_room", ["sofa"]) == provider.score("living_room", ["sofa"])  # analogue row
    assert provider.score("gym", ["bench", "unicorn"]) == [1.0, UNKNOWN]  # wellness centres and hotels have gyms
    assert provider.score("porch", ["bench"]) == [UNKNOWN]  # no building kind has porches
    z = provider.zscore(np.array([[0.9, UNKNOWN], [0.1, 0.5]]))
    assert np.isnan(z[0, 1]) and z[0, 0] > z[1, 1] > z[1, 0]


def test_ontology_build_with_the_procedural_provider(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, cache = tmp_path / "procedural.json", tmp_path / "cache.json"
    assert main(["ontology", "build", "--provider", "procedural", "--out", str(out), "--cache", str(cache)]) == 0
    omega = load_ontology(out)
    assert omega.value("kitchen", "stove") > 0.5 > omega.value("kitchen", "bed")
    assert omega.value("porch", "bed") == NEUTRAL
    assert "beliefscene.procedural rules" in omega.provenance["model"]
    assert "23 queries, 0 from cache" in capsys.readouterr().out
    stored = QueryCache(cache)
    again = build_ontology(ProceduralProvider(), cache=stored, command="again", progress=False)
    assert (stored.hits, stored.misses) == (23, 0)
    np.testing.assert_allclose(again.matrix, omega.matrix, atol=5e-5)  # the file keeps 4 decimals


def test_the_shipped_blend_names_the_procedural_source() -> None:
    from beliefscene.ontology import default_ontology

    sources = {s["provider"]: s["weight"] for s in default_ontology().provenance["sources"]}
    assert sources == {name: w for name, w in DEFAULT_WEIGHTS.items() if w > 0}
    assert sources["procedural"] > 0
