"""Precision and coverage of the open-vocabulary mapper on the 1 659 raw Matterport3D categories.

    python scripts/open_vocab_precision.py [--tsv ../shared/data/mp3d/category_mapping.tsv]
        [--out benchmarks/results/open_vocab_precision.json]

Labels nobody tuned the mapper to: every ``raw_category`` of Matterport3D's ``category_mapping.tsv``
goes through ``OpenVocabulary`` alone (no synonym table). The truth of a category is written here
from the file's own columns: its ``mpcat40`` class where that names one of ours (``TRUTH_BY_MPCAT40``;
a table may be any of the table-like classes), else, for the catch-all mpcat40 classes (misc,
objects, appliances, furniture, ...), the head word of its WordNet synset where that names a class
(``TRUTH_BY_SYNSET``: ``microwave.n.02`` -> microwave), else ``other``. Doors and windows count as
classes. Scores, over categories and weighted by their instance counts:

- precision: of the labels mapped to a class, the share mapped to a right one;
- coverage: of the labels whose truth is a class, the share mapped to a right one;
- other kept: of the labels whose truth is ``other``, the share left ``other``.

Prints the scores and the most frequent wrong mappings; writes the JSON. Without the file it says so
and exits 0.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from beliefscene.core.files import atomic_write_json
from beliefscene.core.labels import OTHER
from beliefscene.ontology.vocabulary import OpenVocabulary

ROOT = Path(__file__).resolve().parents[1]
TSV = ROOT.parent / "shared" / "data" / "mp3d" / "category_mapping.tsv"
OUT = ROOT / "benchmarks" / "results" / "open_vocab_precision.json"

TABLES = frozenset({"table", "dining_table", "desk", "nightstand"})
TRUTH_BY_MPCAT40: dict[str, frozenset[str]] = {
    **{name: frozenset({name}) for name in (
        "chair", "door", "picture", "cabinet", "cushion", "window", "sofa", "bed", "curtain", "plant", "sink",
        "toilet", "stool", "towel", "mirror", "shower", "bathtub", "counter", "fireplace")},
    "table": TABLES,
    "chest_of_drawers": frozenset({"chest_of_drawers", "nightstand"}),
    "tv_monitor": frozenset({"tv"}),
    "lighting": frozenset({"lamp"}),
    "shelving": frozenset({"shelf"}),
    "seating": frozenset({"bench", "chair", "sofa", "stool"}),
}  # fmt: skip
"""mpcat40 classes that are one of ours (or one of a few): the right targets."""
CATCH_ALL = frozenset({"misc", "objects", "appliances", "furniture", "clothes", "unlabeled", "void"})
"""mpcat40 classes that say nothing of the kind: the WordNet synset decides."""
TRUTH_BY_SYNSET: dict[str, frozenset[str]] = {
    **{name: frozenset({name}) for name in (
        "refrigerator", "stove", "oven", "microwave", "vase", "book", "clock", "lamp", "desk", "bench", "mirror",
        "towel", "toilet", "sink", "bathtub", "shower", "fireplace", "cushion", "curtain", "picture", "plant",
        "sofa", "chair", "stool", "bed", "cabinet", "counter", "shelf", "window", "door")},
    "television": frozenset({"tv"}), "television_receiver": frozenset({"tv"}), "pillow": frozenset({"cushion"}),
    "painting": frozenset({"picture"}), "bookcase": frozenset({"shelf"}), "bookshelf": frozenset({"shelf"}),
    "dresser": frozenset({"chest_of_drawers"}), "chest_of_drawers": frozenset({"chest_of_drawers"}),
    "night_table": frozenset({"nightstand"}), "nightstand": frozenset({"nightstand"}), "table": TABLES,
    "couch": frozenset({"sofa"}), "armchair": frozenset({"chair"}), "cupboard": frozenset({"cabinet"}),
    "drape": frozenset({"curtain"}), "washbasin": frozenset({"sink"}), "tub": frozenset({"bathtub"}),
    "countertop": frozenset({"counter"}), "houseplant": frozenset({"plant"}), "range": frozenset({"stove"}),
}  # fmt: skip
"""Head words of WordNet synsets that name one of our classes."""


def truth(mpcat40: str, synset: str) -> frozenset[str]:
    """The right targets of a category: classes, or ``{OTHER}``."""
    if mpcat40 in TRUTH_BY_MPCAT40:
        return TRUTH_BY_MPCAT40[mpcat40]
    head = synset.split(".")[0] if synset else ""
    if mpcat40 in CATCH_ALL and head in TRUTH_BY_SYNSET:
        return TRUTH_BY_SYNSET[head]
    return frozenset({OTHER})


def read_categories(path: Path) -> list[tuple[str, int, frozenset[str]]]:
    """(raw label, instances, right targets) of every row of ``category_mapping.tsv``."""
    with path.open(encoding="utf-8", newline="") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    out = []
    for row in rows:
        label = (row.get("raw_category") or "").strip()
        if label:
            count = int(row["count"]) if (row.get("count") or "").strip().isdigit() else 1
            kind, synset = (row.get("mpcat40") or "").strip(), (row.get("wnsynsetkey") or "").strip()
            out.append((label, count, truth(kind, synset)))
    return out


def _share(hits: float, total: float) -> float | None:
    return round(hits / total, 4) if total else None


def score(rows: Sequence[tuple[str, int, frozenset[str]]], targets: dict[str, str]) -> dict[str, Any]:
    """Precision, coverage and 'other kept', over labels and weighted by instances."""
    out: dict[str, Any] = {}
    for weighting in ("labels", "instances"):
        weight = {label: (1 if weighting == "labels" else count) for label, count, _ in rows}
        mapped = [(w, targets[label] in right) for label, _, right in rows if targets[label] != OTHER
                  for w in (weight[label],)]  # fmt: skip
        classed = [(weight[label], targets[label] in right) for label, _, right in rows if OTHER not in right]
        others = [(weight[label], targets[label] == OTHER) for label, _, right in rows if OTHER in right]
        out[weighting] = {
            "precision": _share(sum(w for w, ok in mapped if ok), sum(w for w, _ in mapped)),
            "coverage": _share(sum(w for w, ok in classed if ok), sum(w for w, _ in classed)),
            "other_kept": _share(sum(w for w, ok in others if ok), sum(w for w, _ in others)),
            "mapped": sum(w for w, _ in mapped),
            "with_a_class": sum(w for w, _ in classed),
            "other": sum(w for w, _ in others),
        }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tsv", type=Path, default=TSV)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if not args.tsv.is_file():
        print(f"{args.tsv} not found: nothing measured")
        return 0
    vocabulary = OpenVocabulary(cache=None)
    if not vocabulary.available:
        print("the embedding extra is not installed", file=sys.stderr)
        return 1
    rows = read_categories(args.tsv)
    matches = vocabulary.match_many(label for label, _, _ in rows)
    targets = {label: matches[label].target for label, _, _ in rows}
    result = score(rows, targets)
    wrong = sorted(((count, label, targets[label], sorted(right)) for label, count, right in rows
                    if targets[label] not in right), reverse=True)  # fmt: skip
    report = {
        "source": str(args.tsv),
        "categories": len(rows),
        "threshold": vocabulary.threshold,
        "scores": result,
        "wrong_by_instances": [
            {"label": label, "mapped": target, "right": right, "instances": count}
            for count, label, target, right in wrong[:60]
        ],
    }
    atomic_write_json(args.out, report)
    for weighting, entry in result.items():
        counts = f"{entry['mapped']} mapped, {entry['with_a_class']} with a class"
        print(f"{weighting:>9}: precision {entry['precision']}, coverage {entry['coverage']}, "
              f"other kept {entry['other_kept']} ({counts})")  # fmt: skip
    print("most frequent wrong mappings:")
    for count, label, target, right in wrong[:25]:
        print(f"  {label!r} -> {target} (right: {', '.join(sorted(right))}; {count} instances)")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
