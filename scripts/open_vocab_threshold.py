"""Choose the open-vocabulary rule's five numbers (``ontology.vocabulary``: ``THRESHOLD``, ``MARGIN``,
``COMPOUND_THRESHOLD``, ``HEAD_THRESHOLD``, ``HEAD_MARGIN``) on one half of the raw Matterport3D
categories, never on the half they are reported on.

    python scripts/open_vocab_threshold.py [--on A|B] [--tsv ../shared/data/mp3d/category_mapping.tsv]

The halves, the truth and the choice are ``scripts/open_vocab_precision.py``'s (``half``, ``truth``,
``choose``: every combination of ``GRID``; the most label coverage among those with label and
instance precision at least ``CHOICE_PRECISION`` on the half). The module ships the choice made on A;
this prints it, the same choice made on the other half, and the scores of each on both halves and on
the free-form phrases of ``tests/fixtures/free_form_labels.tsv``. Without the file it says so and exits 0.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from open_vocab_precision import (
    GRID,
    PHRASES,
    TSV,
    by_half,
    choose,
    embedded,
    free_form_scores,
    half,
    read_categories,
    read_phrases,
    targets_of,
    with_numbers,
)

from beliefscene.ontology.vocabulary import OpenVocabulary


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tsv", type=Path, default=TSV)
    parser.add_argument("--on", choices=("A", "B"), default="A", help="the half to choose on (default A)")
    args = parser.parse_args(argv)
    if not args.tsv.is_file():
        print(f"{args.tsv} not found: nothing chosen")
        return 0
    vocabulary = OpenVocabulary(cache=None)
    if not vocabulary.available:
        print("the embedding extra is not installed", file=sys.stderr)
        return 1
    rows = read_categories(args.tsv)
    parsed, sims = embedded(vocabulary, rows)
    phrases = read_phrases() if PHRASES.is_file() else []
    shipped = {n: getattr(vocabulary, n) for n in GRID}
    for name in (args.on, "B" if args.on == "A" else "A"):
        numbers = choose(vocabulary, parsed, sims, [r for r in rows if half(r[0]) == name])
        if numbers is None:
            print(f"chosen on {name}: no numbers reach the precision")
            continue
        rule = with_numbers(vocabulary, numbers)
        scores = by_half(rows, targets_of(rule, rows, parsed, sims))
        same = " (the module's numbers)" if numbers == shipped else ""
        print(f"chosen on {name}: {numbers}{same}")
        for part in "AB":
            entry = scores[part]
            role = "choosing half" if part == name else "held out"
            print(f"  {part} ({role}): labels precision {entry['labels']['precision']} coverage "
                  f"{entry['labels']['coverage']}; instances precision {entry['instances']['precision']} "
                  f"coverage {entry['instances']['coverage']}")  # fmt: skip
        if phrases:
            print(f"  free-form phrases: {free_form_scores(rule, phrases)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
