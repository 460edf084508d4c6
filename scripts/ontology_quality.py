"""Agreement of ontologies with the room-type/class co-occurrence of real buildings (ROC AUC).

Reads the Matterport3D house and the Gibson 3D Scene Graph building in ``../shared/data`` (not
redistributable; the script stops with a clear message when they are absent), builds the data
reference with ``cooccurrence_ontology`` and prints the AUC of the shipped ontology and of every
provider named with ``--providers`` (answers cached in ``--cache``). ``--figures DIR`` writes one
Omega heatmap per provider.

    python scripts/ontology_quality.py --providers llama-cpp embedding ensemble --figures /tmp/onto
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from beliefscene.core.errors import Issues
from beliefscene.io.gibson import load_gibson
from beliefscene.io.mp3d import load_house
from beliefscene.ontology import (
    Ontology,
    QueryCache,
    agreement_auc,
    build_ontology,
    cooccurrence_ontology,
    default_cache_path,
    default_ontology,
    make_provider,
    plot_ontology,
    scene_room_counts,
)

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
SOURCES = {"mp3d": DATA / "mp3d" / "17DRP5sb8fy.house", "gibson": DATA / "gibson3dsg" / "3DSceneGraph_Allensville.npz"}


def references() -> dict[str, Ontology]:
    """The co-occurrence reference of each building and of both pooled."""
    issues = Issues()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scenes = {"mp3d": load_house(SOURCES["mp3d"], issues), "gibson": load_gibson(SOURCES["gibson"], issues)}
    parts = {name: scene_room_counts(scene) for name, scene in scenes.items()}
    refs = {name: cooccurrence_ontology(types, counts) for name, (types, counts) in parts.items()}
    return refs


def pooled_auc(ontology: Ontology, refs: dict[str, Ontology]) -> float:
    """AUC over the pairs of all references together (each reference keeps its own annotated classes)."""
    from beliefscene.ontology.quality import agreement_pairs, roc_auc

    pairs = [agreement_pairs(ontology, ref) for ref in refs.values()]
    return roc_auc(np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs]))


def report(name: str, ontology: Ontology, refs: dict[str, Ontology], seconds: float | None = None) -> None:
    cells = "  ".join(f"{ref_name} {agreement_auc(ontology, ref):.3f}" for ref_name, ref in refs.items())
    took = f"  ({seconds:.0f} s)" if seconds is not None else ""
    print(f"{name:12s} {cells}  pooled {pooled_auc(ontology, refs):.3f}{took}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--providers", nargs="*", default=[], help="llama-cpp, embedding, ensemble, ollama, openai")
    parser.add_argument("--cache", default=str(default_cache_path()))
    parser.add_argument("--figures", default=None, help="folder for one Omega heatmap per provider")
    args = parser.parse_args(argv)
    missing = [str(p) for p in SOURCES.values() if not p.is_file()]
    if missing:
        print(f"real data not found: {', '.join(missing)}")
        return 1
    refs = references()
    for ref_name, ref in refs.items():
        print(f"reference {ref_name}: {len(ref.rooms)} room types {ref.provenance['rooms_per_type']}")
    try:
        report("shipped", default_ontology(), refs)
    except FileNotFoundError:
        print("shipped      (no resources/ontology.json yet)")
    cache = QueryCache(args.cache)
    for name in args.providers:
        start = time.perf_counter()
        ontology = build_ontology(make_provider(name), cache=cache, progress=False)
        report(name, ontology, refs, time.perf_counter() - start)
        if args.figures:
            plot_ontology(ontology, Path(args.figures) / f"ontology-{name}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
