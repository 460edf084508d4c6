"""How good is an Omega: a heatmap figure and its ROC AUC against a data reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beliefscene.core.files import atomic_save_figure
from beliefscene.ontology.core import Ontology, class_words, room_words


def roc_auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """ROC AUC from ranks (Mann-Whitney U; ties count one half); NaN without both classes."""
    scores = np.asarray(scores, dtype=np.float64).ravel()
    positive = np.asarray(positive, dtype=bool).ravel()
    n_pos = int(positive.sum())
    n_neg = positive.size - n_pos
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    from scipy.stats import rankdata  # scipy.stats takes seconds to import: only when asked

    ranks = rankdata(scores)
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def agreement_pairs(ontology: Ontology, reference: Ontology) -> tuple[np.ndarray, np.ndarray]:
    """Omega values and the reference's presence (value > 0) over the shared room types and classes.

    Classes the reference never contains are left out: their absence says only that the data
    does not annotate them (Gibson knows no curtains), not that no room has one.
    """
    rooms = [r for r in reference.rooms if r in ontology.rooms]
    classes = [c for c in reference.classes if c in ontology.classes]
    ref = reference.aligned(classes)[[reference.rooms.index(r) for r in rooms]] > 0
    ours = ontology.aligned(classes)[[ontology.rooms.index(r) for r in rooms]]
    keep = ref.any(axis=0)
    return ours[:, keep].ravel(), ref[:, keep].ravel()


def agreement_auc(ontology: Ontology, reference: Ontology) -> float:
    """ROC AUC of Omega's values as a predictor of the reference's binary presence."""
    scores, positive = agreement_pairs(ontology, reference)
    return roc_auc(scores, positive)


def plot_ontology(ontology: Ontology, path: str | Path, title: str | None = None) -> Path:
    """A rooms x classes heatmap PNG with readable labels and a colour bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_rooms, n_classes = ontology.matrix.shape
    fig, ax = plt.subplots(figsize=(0.32 * n_classes + 2.5, 0.32 * n_rooms + 2.0))
    image = ax.imshow(ontology.matrix, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
    ax.set_xticks(range(n_classes), [class_words(c) for c in ontology.classes], rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(n_rooms), [room_words(r) for r in ontology.rooms], fontsize=8)
    ax.set_xlabel("object class")
    ax.set_ylabel("room type")
    source = ontology.provenance.get("provider", "?"), ontology.provenance.get("model", "?")
    ax.set_title(title or f"Omega ({source[0]}: {source[1]})", fontsize=9)
    fig.colorbar(image, ax=ax, fraction=0.03, pad=0.02, label="expected in room type")
    fig.tight_layout()
    try:
        return atomic_save_figure(fig, path, dpi=130)
    finally:
        plt.close(fig)
