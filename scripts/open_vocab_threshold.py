"""Choose ``vocabulary.THRESHOLD`` on the held-out free-form phrases: accuracy per threshold.

A phrase is right when it maps to its expected class, or when it is expected to be ``other`` and
maps to ``other``. Prints one line per threshold and the class-only top-1 accuracy (nearest class,
no threshold, over the phrases that have a class). Usage: ``python scripts/open_vocab_threshold.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from beliefscene.ontology.vocabulary import OTHER, OpenVocabulary

PHRASES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "free_form_labels.tsv"


def read_phrases(path: Path = PHRASES) -> list[tuple[str, str]]:
    rows = [line.split("\t") for line in path.read_text("utf-8").splitlines() if line and not line.startswith("#")]
    return [(label, expected.strip()) for label, expected in rows]


def accuracy(vocabulary: OpenVocabulary, phrases: list[tuple[str, str]]) -> float:
    matches = vocabulary.match_many(label for label, _ in phrases)
    return float(np.mean([matches[label].target == expected for label, expected in phrases]))


def main() -> int:
    phrases = read_phrases()
    vocabulary = OpenVocabulary(cache=None)
    if not vocabulary.available:
        print("the embedding extra is not installed", file=sys.stderr)
        return 1
    matches = vocabulary.match_many(label for label, _ in phrases)
    with_class = [(label, e) for label, e in phrases if e != OTHER]
    top1 = np.mean([matches[label].nearest == e for label, e in with_class])
    share_other = np.mean([e == OTHER for _, e in phrases])
    print(f"{len(phrases)} phrases ({len(with_class)} with a class); nearest-class top-1 on those: {top1:.3f}")
    print(f"all 'other' would score {share_other:.3f}")
    for threshold in np.arange(0.30, 0.80, 0.05):
        vocabulary.threshold = float(threshold)
        print(f"threshold {threshold:.2f}: accuracy {accuracy(vocabulary, phrases):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
