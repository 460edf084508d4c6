"""The co-occurrence reference, ROC AUC and the heatmap figure on hand-made values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from beliefscene.ontology import Ontology, agreement_auc, cooccurrence_ontology, plot_ontology, roc_auc


def test_cooccurrence_shares_and_skips() -> None:
    counts = np.array([[1, 0, 2], [0, 0, 1], [0, 3, 0], [5, 5, 5], [0, 0, 0]])
    ref = cooccurrence_ontology(["bathroom", "bathroom", "kitchen", None, "hallway"], counts, classes=("a", "b", "c"))
    assert ref.rooms == ("bathroom", "kitchen")  # untyped and empty rooms say nothing
    np.testing.assert_allclose(ref.matrix, [[0.5, 0.0, 1.0], [0.0, 1.0, 0.0]])
    assert ref.provenance["provider"] == "data" and ref.provenance["rooms_per_type"] == {"bathroom": 2, "kitchen": 1}
    only = cooccurrence_ontology(["bathroom", "kitchen"], counts[1:3], classes=("a", "b", "c"), rooms=["kitchen", "x"])
    assert only.rooms == ("kitchen",)


def test_roc_auc_hand_values() -> None:
    assert roc_auc(np.array([0.9, 0.8, 0.1, 0.2]), np.array([1, 1, 0, 0])) == 1.0
    assert roc_auc(np.array([0.1, 0.2, 0.9, 0.8]), np.array([1, 1, 0, 0])) == 0.0
    assert roc_auc(np.array([0.5, 0.5, 0.5]), np.array([1, 0, 0])) == 0.5  # ties count one half
    # pairs (pos, neg): (0.8>0.3) (0.8>0.6) (0.4>0.3) (0.4<0.6) -> 3 of 4
    assert roc_auc(np.array([0.8, 0.4, 0.3, 0.6]), np.array([1, 1, 0, 0])) == 0.75
    assert np.isnan(roc_auc(np.array([0.1, 0.2]), np.array([1, 1])))


def test_agreement_uses_shared_rooms_and_annotated_classes() -> None:
    omega = Ontology(("bathroom", "kitchen", "gym"), ("toilet", "stove", "curtain"), np.array(
        [[0.9, 0.2, 0.9], [0.1, 0.7, 0.0], [0.5, 0.5, 0.5]]))  # fmt: skip
    counts = np.array([[1, 0, 0], [0, 1, 0]])
    ref = cooccurrence_ontology(["bathroom", "kitchen"], counts, ("toilet", "stove", "curtain"))
    assert agreement_auc(omega, ref) == 1.0  # curtain is never annotated and gym is not in the data
    flipped = Ontology(omega.rooms, omega.classes, 1.0 - omega.matrix)
    assert agreement_auc(flipped, ref) == 0.0


def test_plot_ontology(tmp_path: Path) -> None:
    omega = Ontology(("bathroom", "tv_room"), ("toilet", "tv"), np.array([[0.9, 0.1], [0.0, 1.0]]))
    path = plot_ontology(omega, tmp_path / "o.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("bad", [np.zeros((2, 2)), np.zeros((3, 3))])
def test_cooccurrence_shape_check(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        cooccurrence_ontology(["a", "b", "c"], bad, classes=("x", "y"))
