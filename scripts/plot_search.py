"""Figure of the search output for docs/search.md: a room, its search distribution and its search plan.

    python scripts/plot_search.py [--run RUN] [--seed 3] [--out docs/images/search_plan.png]

Draws an unseen procedural building (domain-randomised, seed ``--seed``), hides objects as BSG
samples do, predicts with the run (default: the shipped model) and plots, for the first hidden
object whose class has at least one other room: the observed objects, the search distribution of the
object's class and the search plan (the visiting order of its first cells), with the hidden object's
footprint outlined and its search cost under the plan and under a uniform search.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from beliefscene.composition.plans import plan_scores
from beliefscene.core.classes import FIXED_TO_WALL
from beliefscene.data.dataset import build_from_scenes
from beliefscene.learning.batch import BatchBuilder
from beliefscene.learning.inference import load_run
from beliefscene.learning.metrics import search_cost
from beliefscene.procedural import generate_building
from beliefscene.procedural.realism import randomise


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", default=None)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("docs/images/search_plan.png"))
    args = parser.parse_args()
    import tempfile

    scene = randomise(generate_building(args.seed), np.random.default_rng(args.seed))
    predictor = load_run(args.run)
    with tempfile.TemporaryDirectory() as tmp:
        dataset = build_from_scenes(iter([scene]), Path(tmp) / "d", "figure", seed=args.seed, samples=1, workers=1)
        batch = BatchBuilder(dataset).build([0])
    search = predictor.predict_outputs(batch).search.numpy()
    sizes = batch.hidden_masks.reshape(len(batch.hidden_masks), -1).sum(1)
    seen = batch.inputs.numpy().reshape(batch.num_rooms, -1).sum(1)[batch.hidden_room]
    wall = np.isin([predictor.classes[c] for c in batch.hidden_class], sorted(FIXED_TO_WALL))
    # a floor object of a few cells in a room with something seen: the plan's spread shows
    pick = int(np.argmax(((sizes >= 3) & ~wall) + 0.001 * seen))
    room, cls = int(batch.hidden_room[pick]), int(batch.hidden_class[pick])
    footprint = batch.hidden_masks[pick]
    q = search[room, cls]
    plan = plan_scores(q[None])[0]
    cost_plan = float(search_cost(footprint[None], plan[None])[0])
    cost_uniform = float(search_cost(footprint[None], np.ones((1, *q.shape)))[0])
    name = predictor.classes[cls]
    observed = batch.inputs[room].numpy()
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.2), dpi=110)
    seen = np.where(observed.max(0) > 0, observed.argmax(0), -1).astype(float)
    axes[0].imshow(np.ma.masked_less(seen, 0), origin="lower", cmap="tab20", vmin=0, vmax=35)
    axes[0].set_title("observed objects (colour = class)")
    axes[1].imshow(q, origin="lower", cmap="magma")
    axes[1].set_title(f"search distribution: {name}")
    order = np.where(plan > 0, plan.max() - plan + 1, np.nan)
    axes[2].imshow(order, origin="lower", cmap="viridis_r")
    for r, c in zip(*np.nonzero(plan > plan.max() - 12), strict=True):
        axes[2].text(c, r, str(int(plan.max() - plan[r, c] + 1)), ha="center", va="center", fontsize=7, color="w")
    axes[2].set_title(f"search plan (first {int((plan > 0).sum())} cells; rest random)")
    for ax in axes:
        ax.imshow(np.ma.masked_where(~footprint, footprint), origin="lower", cmap="cool", alpha=0.6)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(
        f"hidden {name} (cyan cells): found after {cost_plan:.0%} of the room with the plan, "
        f"{cost_uniform:.0%} with a uniform search (expected)"
    )
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
