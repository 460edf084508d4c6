"""ROC AUC of every Omega source, and of their weighted ensemble, against each real building.

    python scripts/ontology_auc.py [--cache FILE] [--out benchmarks/results/ontology_auc.json]
                                   [--figure docs/images/ontology.png] [--write-ontology FILE]

The references are the room-type/class co-occurrence of each real building in ``../shared/data``
(Gibson 3D Scene Graph Allensville, Benevolence, Collierville; Matterport3D 17DRP5sb8fy), labels
mapped by the synonym table (``quality.agreement_auc``: classes a building never annotates are left
out). The real data is used only to evaluate and to choose the ensemble weights: a grid search
over the weights of the four sources (ProcTHOR annotations, SmolLM2 and Gemma 3 with several
phrasings, embedding) maximises the smallest AUC over the buildings (ties: the mean). Because four
buildings are few, it also reports leave-one-building-out: weights chosen on three buildings,
AUC on the fourth. Language-model answers come from the query cache (``--cache``) when present;
anything missing is computed (Gemma 3: about a minute per room type on 2 cores).
"""

from __future__ import annotations

import argparse
import itertools
import json
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.core.labels import CLASSES
from beliefscene.lab.real import load_building, validation_buildings
from beliefscene.ontology import ROOMS, Ontology, QueryCache, agreement_auc, cooccurrence_ontology, default_cache_path
from beliefscene.ontology.annotations import AnnotationProvider
from beliefscene.ontology.build import build_ontology, omega, zscores
from beliefscene.ontology.core import default_ontology, save_ontology, scene_room_counts
from beliefscene.ontology.ensemble import (
    DEFAULT_WEIGHTS,
    GEMMA_PHRASINGS,
    SMOLLM_PHRASINGS,
    Blend,
    combine,
    default_blend,
    phrasings,
    squash,
)
from beliefscene.ontology.procedural import ProceduralProvider
from beliefscene.ontology.providers import PHRASINGS, EmbeddingProvider, LlamaCppProvider, gemma_gguf

ROOT = Path(__file__).resolve().parents[1]
BUILDINGS = validation_buildings()
GRID = (0.0, 0.5, 1.0, 2.0)
"""Weights tried for each ensemble source."""
TABLES = ("procthor", "procedural")
"""Sources whose raw scores are presence values: reported stand-alone as they are, not squashed."""


def references() -> dict[str, Ontology]:
    """The co-occurrence reference of each real building."""
    return {name: cooccurrence_ontology(*scene_room_counts(load_building(path))) for name, path in BUILDINGS.items()}


def aucs(matrix: np.ndarray, refs: dict[str, Ontology]) -> dict[str, float]:
    ontology = Ontology(ROOMS, CLASSES, matrix)
    return {name: round(agreement_auc(ontology, ref), 4) for name, ref in refs.items()}


def choose(zs: dict[str, np.ndarray], refs: dict[str, Ontology]) -> tuple[dict[str, float], dict[str, float]]:
    """The grid weights whose blend has the largest minimum AUC over ``refs`` (then the largest mean)."""
    names = list(zs)
    best: tuple[float, float] = (-1.0, -1.0)
    best_w: dict[str, float] = {}
    best_auc: dict[str, float] = {}
    for combo in itertools.product(GRID, repeat=len(names)):
        if sum(combo) == 0 or (max(combo) < 1.0):  # a common scale of all weights is the same blend
            continue
        matrix = squash(combine([zs[n] for n in names], combo))
        result = aucs(matrix, refs)
        key = (min(result.values()), float(np.mean(list(result.values()))))
        if key > best:
            best, best_w, best_auc = key, dict(zip(names, combo, strict=True)), result
    return best_w, best_auc


def plot(matrix: np.ndarray, auc: dict[str, float], path: Path, title: str) -> None:
    """Omega as a heatmap with the AUC per real building beside it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beliefscene.core.files import atomic_save_figure
    from beliefscene.ontology.core import class_words, room_words

    fig, (ax, side) = plt.subplots(1, 2, figsize=(15.5, 8.2), gridspec_kw={"width_ratios": [6.0, 1.0]})
    image = ax.imshow(matrix, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(CLASSES)), [class_words(c) for c in CLASSES], rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(ROOMS)), [room_words(r) for r in ROOMS], fontsize=8)
    ax.set_xlabel("object class")
    ax.set_ylabel("room type")
    ax.set_title(title, fontsize=9)
    fig.colorbar(image, ax=ax, fraction=0.03, pad=0.02, label="Omega: expected in room type")
    names = list(auc)
    side.barh(range(len(names)), [auc[n] for n in names], color="#4c72b0")
    for i, n in enumerate(names):
        side.text(auc[n] - 0.01, i, f"{auc[n]:.3f}", va="center", ha="right", color="white", fontsize=9)
    side.set_yticks(range(len(names)), names, fontsize=9)
    side.invert_yaxis()
    side.set_xlim(0.5, 1.0)
    side.axvline(0.85, color="grey", linestyle="--", linewidth=1)
    side.set_xlabel("ROC AUC vs real\nco-occurrence")
    side.set_title("real buildings", fontsize=9)
    fig.tight_layout()
    atomic_save_figure(fig, path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cache", default=str(default_cache_path()))
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "ontology_auc.json"))
    parser.add_argument("--figure", default=None, help="PNG of the chosen ensemble's Omega with its AUCs")
    parser.add_argument("--write-ontology", default=None, help="write the ensemble with DEFAULT_WEIGHTS here")
    parser.add_argument("--without", nargs="*", default=[], help="leave these sources out (e.g. gemma3: slow)")
    args = parser.parse_args(argv)
    missing = [str(p) for p in BUILDINGS.values() if not p.is_file()]
    if missing:
        print(f"real data not found: {', '.join(missing)}")
        return 1
    refs = references()
    cache = QueryCache(args.cache)
    smol, gemma = LlamaCppProvider(), LlamaCppProvider(gemma_gguf())
    members: dict[str, Any] = {
        "procthor": AnnotationProvider(),
        "smollm2": phrasings(smol, PHRASINGS[:SMOLLM_PHRASINGS]),
        "gemma3": phrasings(gemma, PHRASINGS[:GEMMA_PHRASINGS]),
        "embedding": EmbeddingProvider(),
        "procedural": ProceduralProvider(),
    }
    rows: dict[str, dict[str, float]] = {}
    seconds: dict[str, float] = {}

    def report(name: str, matrix: np.ndarray, took: float | None = None) -> None:
        rows[name] = aucs(matrix, refs)
        cells = "  ".join(f"{b} {v:.3f}" for b, v in rows[name].items())
        extra = f"  ({took:.0f} s)" if took is not None else ""
        print(f"{name:34s} {cells}  min {min(rows[name].values()):.3f}{extra}", flush=True)

    report("shipped (resources/ontology.json)", default_ontology().aligned(CLASSES))
    single = {"smollm2 1 phrasing, class-centred": smol, "gemma3 1 phrasing, class-centred": gemma}
    if "gemma3" in args.without:
        del single["gemma3 1 phrasing, class-centred"]
    for name, provider in single.items():
        report(name, omega(provider, ROOMS, CLASSES, cache, progress=False))
    for k, (prefix, cont) in enumerate(PHRASINGS[:SMOLLM_PHRASINGS]):
        for model, base in (("smollm2", smol), ("gemma3", gemma))[
            : 2 if k < GEMMA_PHRASINGS and "gemma3" not in args.without else 1
        ]:
            z = zscores(base.rephrased(prefix, cont), ROOMS, CLASSES, cache, progress=False)
            report(f"{model} phrasing {k + 1}, double-centred", squash(z))
    zs: dict[str, np.ndarray] = {}
    members = {k: v for k, v in members.items() if k not in args.without}
    for name, member in members.items():
        start = time.perf_counter()
        zs[name] = zscores(member, ROOMS, CLASSES, cache, progress=False)
        seconds[name] = time.perf_counter() - start
        label = f"{name} ({len(member.members)} phrasings, PMI)" if isinstance(member, Blend) else name
        report(label, omega(member, ROOMS, CLASSES, cache, False) if name in TABLES else squash(zs[name]))
    weights, _ = choose(zs, refs)
    report(f"ensemble, weights chosen on all 4 {weights}", squash(combine(list(zs.values()), list(weights.values()))))
    default = {n: w for n, w in DEFAULT_WEIGHTS.items() if n in zs}
    report(f"ensemble, DEFAULT_WEIGHTS {default}", squash(combine([zs[n] for n in default], list(default.values()))))
    held_out: dict[str, dict[str, object]] = {}
    for name in refs:
        others = {k: v for k, v in refs.items() if k != name}
        w, _ = choose(zs, others)
        held_out_auc = aucs(squash(combine(list(zs.values()), list(w.values()))), {name: refs[name]})
        held_out[name] = {"weights": w, "auc": held_out_auc[name]}
    print("leave one building out (weights chosen on the other three):")
    for name, entry in held_out.items():
        print(f"  {name:12s} AUC {entry['auc']:.3f} with weights {entry['weights']}")
    result: dict[str, Any] = {
        "references": {n: ref.provenance["rooms_per_type"] for n, ref in refs.items()},
        "auc": rows,
        "chosen_weights": weights,
        "default_weights": DEFAULT_WEIGHTS,
        "leave_one_building_out": held_out,
        "seconds_from_cache": {k: round(v, 1) for k, v in seconds.items()},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n", "utf-8")
    print(f"wrote {out}")
    if args.write_ontology or args.figure:
        blend = default_blend()
        command = shlex.join(["python", "scripts/ontology_auc.py", *(argv if argv is not None else sys.argv[1:])])
        ontology = build_ontology(blend, cache=cache, command=command, progress=False)
        if args.write_ontology:
            print(f"wrote {save_ontology(ontology, args.write_ontology)}")
        if args.figure:
            auc = aucs(ontology.aligned(CLASSES), refs)
            title = "Omega, weighted blend: " + " + ".join(f"{w:g} x {m.name}" for m, w in blend.members)
            plot(ontology.aligned(CLASSES), auc, Path(args.figure), title)
            print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
