"""Per-class heatmap panels of one room."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from beliefscene.labels import CLASSES


def plot_room_heatmaps(
    heatmaps: NDArray[np.floating],
    path: str | Path,
    title: str,
    classes: Sequence[str] = CLASSES,
    min_mass: float = 1e-6,
) -> None:
    """One small panel per class whose map holds more than ``min_mass``; ``heatmaps`` is ``[C, S, S]``.

    Row = y, col = x, origin lower-left (``imshow(origin="lower")``), as in ``heatmaps.py``.
    """
    maps = np.asarray(heatmaps, dtype=np.float64)
    present = [i for i in range(min(len(classes), maps.shape[0])) if maps[i].sum() > min_mass]
    cols = min(6, max(1, len(present)))
    rows = max(1, math.ceil(len(present) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.9 * cols, 2.1 * rows + 0.5), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, index in zip(axes.ravel(), present, strict=False):
        ax.imshow(maps[index], origin="lower", cmap="viridis", vmin=0.0, vmax=max(1e-9, float(maps[index].max())))
        ax.set_title(f"{classes[index]} ({maps[index].max():.2f})", fontsize=7)
    if not present:
        axes[0, 0].text(0.5, 0.5, "no class present", ha="center", va="center", fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
