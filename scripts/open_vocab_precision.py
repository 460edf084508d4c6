"""Precision and coverage of the open-vocabulary mapper on the 1 659 raw Matterport3D categories,
held out, and how the labels of the four validation buildings are mapped.

    python scripts/open_vocab_precision.py [--tsv ../shared/data/mp3d/category_mapping.tsv]
        [--data ../shared/data] [--out benchmarks/results/open_vocab_precision.json] [--choose-on A|B]

**Measurement set.** Every ``raw_category`` of Matterport3D's ``category_mapping.tsv`` goes through
``OpenVocabulary`` alone (no synonym table). The truth of a category is written here from the file's
own columns: its ``mpcat40`` class where that names one of ours (``TRUTH_BY_MPCAT40``; a table may be
any of the table-like classes), else, for the catch-all mpcat40 classes (misc, objects, appliances,
furniture, ...), the head word of its WordNet synset where that names a class (``TRUTH_BY_SYNSET``:
``microwave.n.02`` -> microwave), else ``other``. Doors and windows count as classes. mpcat40 files a
part under its whole (doorframe -> door, shower wall -> shower, as ``docs/classes.md`` does), so a
part left ``other`` is a coverage miss; ``parts_as_other`` scores the same with those parts
(``PARTS``) counted ``other`` instead. ``outside_the_table`` scores only the 845 categories the synonym
table does not know: the labels the mapper meets in a run.

Three fixes of plainly wrong truth (issue 21, second version; each listed here, none loosens a
category the rule got wrong into a right one by its own words):

- ``TRUTH_BY_SYNSET`` also names the synsets that are a kind of a class by WordNet's own word
  (``wall_clock``, ``alarm_clock``, ``grandfather_clock``, ``electric_refrigerator``, ``shower_stall``,
  ``lighting_fixture``), and ``wardrobe`` (cabinet), ``shrubbery`` and ``hedge`` (plant);
- ``TRUTH_BY_LABEL``: the 505 catch-all categories without a synset say nothing of their kind (the
  file's mpcat40 ``misc`` is "no synset"), and all were counted ``other``: ``television``, ``wall tv``,
  ``vessel sink``, ``drawer desk``, ... Every one of the 505 was read once, by hand, not by the
  mapper's output, and the 91 that are one of our classes are listed;
- ``NOT_THE_CLASS``: five mpcat40 rows that are not their class (a whiteboard and a bulletin board
  are no TV, an easel and a tripod no shelf, a reflection no picture) count ``other``.

**Held out.** The categories are split in two halves by the first byte of the SHA-256 of the raw
label (even: A, odd: B; ``half``). ``--choose-on A`` chooses the rule's five numbers
(``ontology.vocabulary``: ``THRESHOLD``, ``MARGIN``, ``COMPOUND_THRESHOLD``, ``HEAD_THRESHOLD``,
``HEAD_MARGIN``) on one half (``choose``: the most label coverage with label and instance precision at
least ``CHOICE_PRECISION``, 0.93, three points above issue 21's 0.9 to leave room for the other half);
the module ships the choice made on A, so the scores of B are the held-out result. Both ways: the
choice made on B, scored on A (``--choose-on`` prints the choice made on the half it names and on the
other, the scores of each on both halves and on the free-form phrases of
``tests/fixtures/free_form_labels.tsv``, and writes nothing). The prototypes and the parsing rules were
written by hand (see ``ontology.vocabulary``), not chosen on either half.

Scores, over categories and weighted by their instance counts:

- precision: of the labels mapped to a class, the share mapped to a right one;
- coverage: of the labels whose truth is a class, the share mapped to a right one;
- other kept: of the labels whose truth is ``other``, the share left ``other``.

**Validation buildings** (second section, skipped when the files are not there): every distinct raw
object label of the three Gibson buildings and the Matterport house 17DRP5sb8fy, read as the CLI reads
them (``load_any`` then ``resolve_labels``), with its class and whether the synonym table or the mapper
gave it. A mapping is flagged across meanings when the label is a Matterport raw category and the
class is not in its truth.

Prints the scores, the wrong mappings and the building labels; writes the JSON. Without the file it
says so and exits 0.
"""

from __future__ import annotations

import argparse
import copy
import csv
import hashlib
import itertools
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from beliefscene.core.files import atomic_write_json
from beliefscene.core.labels import OTHER, lookup_label
from beliefscene.lab.common import default_data_dir
from beliefscene.lab.real import VALIDATION_BUILDINGS
from beliefscene.ontology.vocabulary import LabelMatch, OpenVocabulary, ParsedLabel

ROOT = Path(__file__).resolve().parents[1]
DATA = default_data_dir()
TSV = DATA / "mp3d" / "category_mapping.tsv"
OUT = ROOT / "benchmarks" / "results" / "open_vocab_precision.json"
PHRASES = ROOT / "tests" / "fixtures" / "free_form_labels.tsv"
BUILDINGS = tuple(VALIDATION_BUILDINGS.values())

Row = tuple[str, int, frozenset[str]]
"""(raw label, instances, right targets) of one category."""


def _set(*names: str) -> frozenset[str]:
    return frozenset(names)


TABLES = _set("table", "dining_table", "desk", "nightstand")
SEATING = _set("bench", "chair", "sofa", "stool")
TRUTH_BY_MPCAT40: dict[str, frozenset[str]] = {
    **{name: _set(name) for name in (
        "chair", "door", "picture", "cabinet", "cushion", "window", "sofa", "bed", "curtain", "plant", "sink",
        "toilet", "stool", "towel", "mirror", "shower", "bathtub", "counter", "fireplace")},
    "table": TABLES,
    "chest_of_drawers": _set("chest_of_drawers", "nightstand"),
    "tv_monitor": _set("tv"),
    "lighting": _set("lamp"),
    "shelving": _set("shelf"),
    "seating": SEATING,
}  # fmt: skip
"""mpcat40 classes that are one of ours (or one of a few): the right targets."""
CATCH_ALL = frozenset({"misc", "objects", "appliances", "furniture", "clothes", "unlabeled", "void"})
"""mpcat40 classes that say nothing of the kind: the WordNet synset decides."""
TRUTH_BY_SYNSET: dict[str, frozenset[str]] = {
    **{name: _set(name) for name in (
        "refrigerator", "stove", "oven", "microwave", "vase", "book", "clock", "lamp", "desk", "bench", "mirror",
        "towel", "toilet", "sink", "bathtub", "shower", "fireplace", "cushion", "curtain", "picture", "plant",
        "sofa", "chair", "stool", "bed", "cabinet", "counter", "shelf", "window", "door")},
    "television": _set("tv"), "television_receiver": _set("tv"), "pillow": _set("cushion"),
    "painting": _set("picture"), "bookcase": _set("shelf"), "bookshelf": _set("shelf"),
    "dresser": _set("chest_of_drawers"), "chest_of_drawers": _set("chest_of_drawers"),
    "night_table": _set("nightstand"), "nightstand": _set("nightstand"), "table": TABLES,
    "couch": _set("sofa"), "armchair": _set("chair"), "cupboard": _set("cabinet"),
    "drape": _set("curtain"), "washbasin": _set("sink"), "tub": _set("bathtub"),
    "countertop": _set("counter"), "houseplant": _set("plant"), "range": _set("stove"),
    # a kind of a class by WordNet's own word, and three plain kinds (issue 21, second version)
    "wall_clock": _set("clock"), "alarm_clock": _set("clock"), "grandfather_clock": _set("clock"),
    "electric_refrigerator": _set("refrigerator"), "shower_stall": _set("shower"), "lighting_fixture": _set("lamp"),
    "wardrobe": _set("cabinet"), "shrubbery": _set("plant"), "hedge": _set("plant"),
}  # fmt: skip
"""Head words of WordNet synsets that name one of our classes."""
TRUTH_BY_LABEL: dict[str, frozenset[str]] = {
    **dict.fromkeys(("led tv", "television", "wall tv", "tv3"), _set("tv")),
    **dict.fromkeys(("stovetop", "cooktop", "cooker unit"), _set("stove")), "oven and stove": _set("oven", "stove"),
    **dict.fromkeys(("toilet sink", "sink / basin", "vessel sink", "bath sink"), _set("sink")),
    **dict.fromkeys(("drawer desk", "wall desk"), _set("desk")),
    **dict.fromkeys(("small table / stand", "stand/table", "table /w books"), TABLES),
    "hearth": _set("fireplace"), "bed curtain": _set("curtain"),
    **dict.fromkeys(("ceiling window", "door window", "window /w pictures"), _set("window")),
    **dict.fromkeys(("mirror door", "toilet sliding door", "ceiling door", "attic door", "tarrace door",
                     "sliding glass door", "toilet stall door"), _set("door")),
    **dict.fromkeys(("fish picture", "photo in frame", "painting frame", "art frames", "wall hanging decoration"),
                    _set("picture")),
    **dict.fromkeys(("table vase", "yellow egg shaped vase"), _set("vase")),
    **dict.fromkeys(("decorative plant", "table plant", "bonsai tree", "foliage", "christmas tree"), _set("plant")),
    **dict.fromkeys(("round cushion", "table cushion"), _set("cushion")),
    "round footstool": _set("stool"),
    **dict.fromkeys(("set of armchairs", "row of theater chairs", "chair /w books"), _set("chair")),
    "row of theater seats": SEATING,
    **dict.fromkeys(("high shelf", "shelf cubby", "shelf cubbies", "closet shelving", "shelves /otherroom",
                     "shelves / other room", "shelf /w art", "towel bar shelf", "wall soap shelf", "shower soap shelf",
                     "whineshelf", "soap displensor shelf in shower"), _set("shelf")),
    "shelf / cabinet": _set("shelf", "cabinet"),
    **dict.fromkeys(("wall showcase", "hutch", "cabinet /w cluttered art"), _set("cabinet")),
    "cabinet counter": _set("cabinet", "counter"),
    **dict.fromkeys(("bed small", "crib"), _set("bed")), "bed stand": _set("nightstand"),
    **dict.fromkeys(("drawers for clothes", "chest drawer"), _set("chest_of_drawers")),
    "fireplace mirror": _set("mirror"),
    **dict.fromkeys(("garage light", "table light", "fluorescent light", "bed light", "falling light",
                     "fireplace sconce"), _set("lamp")),
    "jacuzzi": _set("bathtub"), "shower cabin": _set("shower"), "worktop": _set("counter"),
}  # fmt: skip
"""Catch-all categories without a synset that are one of our classes (all 505 read by hand)."""
NOT_THE_CLASS = frozenset({"whiteboard", "bulletin board", "easel", "tripod", "reflection"})
"""mpcat40 rows that are not their class: ``other``."""
PARTS = frozenset({
    "chair bottom", "doorframe", "door frame", "doorway", "archway", "brick archway", "doorknob",
    "doorframe / other room", "doorframe \\other room", "door frame 3", "doorfra,e", "dooframe",
    "door frame fireplace wall", "doorr frame", "doorgrame", "door frame wall entry", "doorframe / upstairs room",
    "big door frame", "window frame", "windowframe", "windowsill", "window sill", "windows sill", "window / frame",
    "window  frame", "window frame / other room", "window frame /reflection", "window frames", "window screen",
    "bedframe", "headboard", "bedpost", "bed sheet", "bed back rest", "bed runner", "bed frame", "bed headboard",
    "bed rest", "mattress", "bedstead", "shower curtain rod", "curtain rod", "shower rod", "back splash sink",
    "washbasin top", "toilet seat", "toilet cistern", "mirror frame", "mirrorframe", "shower wall", "shower floor",
    "shower ceiling", "shower door", "shower door frame", "shower doorframe", "shower wall cubby",
    "shower wall /otherroom", "showe wall", "showerfloor", "shower floor surround", "shower floor /otherroom",
    "mantle", "mantel", "massage table base", "coffee table leg", "lampshade", "lamp base", "bench back",
    "cabinet top",
})  # fmt: skip
"""mpcat40 rows that are a part of their class's thing, not the thing (``parts_as_other`` only)."""

CHOICE_PRECISION = 0.93
"""Least label and instance precision on the choosing half for a choice of the rule's numbers."""
GRID: dict[str, tuple[float, ...]] = {
    "threshold": (0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9),
    "margin": (0.0, 0.05, 0.1),
    "compound_threshold": (0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8),
    "head_threshold": (0.5, 0.6, 0.7, 0.8),
    "head_margin": (0.0, 0.03),
}
"""The numbers ``choose`` tries (every combination)."""
PREVIOUS = {
    "rule": "v2: one threshold 0.50 on 'a {label} in a home', the 100 prototypes of v2 (issue 21, first version)",
    "A": {"labels": {"precision": 0.5541, "coverage": 0.7317}, "instances": {"precision": 0.8254, "coverage": 0.8175}},
    "B": {"labels": {"precision": 0.5918, "coverage": 0.7148}, "instances": {"precision": 0.9203, "coverage": 0.7015}},
    "all": {"labels": {"precision": 0.572, "coverage": 0.7233}, "instances": {"precision": 0.8701, "coverage": 0.7552}},
    "all_before_the_truth_fixes": {"labels": {"precision": 0.482, "coverage": 0.7175},
                                   "instances": {"precision": 0.8659, "coverage": 0.7567}},
    "free_form": {"accuracy": 0.7308, "precision": 0.697, "recall": 0.4694},
}  # fmt: skip
"""The previous rule, measured on this truth and these halves (and on the old truth, all categories)."""


def truth(label: str, mpcat40: str, synset: str, parts_as_other: bool = False) -> frozenset[str]:
    """The right targets of a category: classes, or ``{OTHER}``."""
    if label in NOT_THE_CLASS or (parts_as_other and label in PARTS):
        return _set(OTHER)
    if mpcat40 in TRUTH_BY_MPCAT40:
        return TRUTH_BY_MPCAT40[mpcat40]
    if mpcat40 in CATCH_ALL:
        head = synset.split(".")[0] if synset else ""
        if head in TRUTH_BY_SYNSET:
            return TRUTH_BY_SYNSET[head]
        if not synset and label in TRUTH_BY_LABEL:
            return TRUTH_BY_LABEL[label]
    return _set(OTHER)


def read_categories(path: Path, parts_as_other: bool = False) -> list[Row]:
    """(raw label, instances, right targets) of every row of ``category_mapping.tsv``."""
    with path.open(encoding="utf-8", newline="") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    out = []
    for row in rows:
        label = (row.get("raw_category") or "").strip()
        if label:
            count = int(row["count"]) if (row.get("count") or "").strip().isdigit() else 1
            kind, synset = (row.get("mpcat40") or "").strip(), (row.get("wnsynsetkey") or "").strip()
            out.append((label, count, truth(label, kind, synset, parts_as_other)))
    return out


def half(label: str) -> str:
    """``"A"`` or ``"B"``: the parity of the first byte of the label's SHA-256."""
    return "AB"[hashlib.sha256(label.encode("utf-8")).digest()[0] % 2]


def _share(hits: float, total: float) -> float | None:
    return round(hits / total, 4) if total else None


def score(rows: Sequence[Row], targets: Mapping[str, str]) -> dict[str, Any]:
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


def by_half(rows: Sequence[Row], targets: Mapping[str, str]) -> dict[str, Any]:
    """``score`` of half A, half B and all categories."""
    return {
        "A": score([r for r in rows if half(r[0]) == "A"], targets),
        "B": score([r for r in rows if half(r[0]) == "B"], targets),
        "all": score(rows, targets),
    }


def with_numbers(vocabulary: OpenVocabulary, numbers: Mapping[str, float]) -> OpenVocabulary:
    """A copy of ``vocabulary`` (sharing its similarities) with the rule's numbers set."""
    other = copy.copy(vocabulary)
    for name, value in numbers.items():
        setattr(other, name, value)
    return other


def embedded(
    vocabulary: OpenVocabulary, rows: Sequence[Row]
) -> tuple[dict[str, ParsedLabel], Mapping[str, Sequence[float]]]:
    """Every category's parsed label and the similarities of all their texts (one embedding pass), for
    ``OpenVocabulary.decide`` under any numbers."""
    parsed = {label: vocabulary.parse(label) for label, _, _ in rows}
    return parsed, vocabulary.similarities(t for p in parsed.values() for t in p.texts)


def targets_of(
    rule: OpenVocabulary, rows: Sequence[Row], parsed: Mapping[str, ParsedLabel], sims: Mapping[str, Sequence[float]]
) -> dict[str, str]:
    """Raw category -> the class (or ``other``) ``rule`` maps it to."""
    return {label: rule.decide(parsed[label], sims).target for label, _, _ in rows}


def _relevant(parsed: ParsedLabel) -> tuple[str, ...]:
    """The numbers one label's decision reads."""
    if parsed.head is not None:
        return ("compound_threshold", "head_threshold", "head_margin")
    return ("threshold", "margin", "compound_threshold") if parsed.alternatives else ("threshold", "margin")


def choose(
    vocabulary: OpenVocabulary,
    parsed: Mapping[str, ParsedLabel],
    sims: Mapping[str, Sequence[float]],
    rows: Sequence[Row],
    grid: Mapping[str, Sequence[float]] = GRID,
    least: float = CHOICE_PRECISION,
) -> dict[str, float] | None:
    """The numbers of ``grid`` with the most label coverage on ``rows`` (then instance coverage, then the
    first in grid order) among those whose label and instance precision are at least ``least``; None
    when none is. Each label is decided once per combination of the numbers it reads."""
    names = list(grid)
    decided: dict[tuple[str, tuple[float, ...]], bool | None] = {}
    best: tuple[float, float] | None = None
    chosen: dict[str, float] | None = None
    for values in itertools.product(*(grid[n] for n in names)):
        numbers = dict(zip(names, values, strict=True))
        rule = with_numbers(vocabulary, numbers)
        sums = [0.0] * 8  # labels: mapped, mapped right, with a class, found; then the same by instances
        for label, count, right in rows:
            key = (label, tuple(numbers[n] for n in _relevant(parsed[label])))
            if key not in decided:
                target = rule.decide(parsed[label], sims).target
                decided[key] = None if target == OTHER else target in right
            outcome = decided[key]
            for offset, weight in ((0, 1), (4, count)):
                if outcome is not None:
                    sums[offset] += weight
                    sums[offset + 1] += weight * outcome
                if OTHER not in right:
                    sums[offset + 2] += weight
                    sums[offset + 3] += weight * bool(outcome)
        if not sums[0] or sums[1] / sums[0] < least or sums[5] / max(sums[4], 1) < least:
            continue
        coverage = (sums[3] / max(sums[2], 1), sums[7] / max(sums[6], 1))
        if best is None or coverage > best:
            best, chosen = coverage, numbers
    return chosen


def read_phrases(path: Path = PHRASES) -> list[tuple[str, str]]:
    """(phrase, expected target) of the held-out free-form phrase list."""
    rows = [line.split("\t") for line in path.read_text("utf-8").splitlines() if line and not line.startswith("#")]
    return [(label, expected.strip()) for label, expected in rows]


def free_form_scores(vocabulary: OpenVocabulary, phrases: Sequence[tuple[str, str]]) -> dict[str, Any]:
    """Accuracy, precision and recall on the free-form phrases (never part of the Matterport halves)."""
    matches = vocabulary.match_many(label for label, _ in phrases)
    mapped = [(matches[label].target, e) for label, e in phrases if matches[label].mapped]
    with_class = [(matches[label].target, e) for label, e in phrases if e != OTHER]
    return {
        "phrases": len(phrases),
        "accuracy": _share(sum(matches[label].target == e for label, e in phrases), len(phrases)),
        "precision": _share(sum(t == e for t, e in mapped), len(mapped)),
        "recall": _share(sum(t == e for t, e in with_class), len(with_class)),
        "all_other_accuracy": _share(sum(e == OTHER for _, e in phrases), len(phrases)),
    }


def building_labels(
    paths: Iterable[Path], vocabulary: OpenVocabulary, categories: Mapping[str, frozenset[str]]
) -> list[dict[str, Any]]:
    """Every distinct raw object label of each building, read as the CLI reads it, with its class (``-``:
    the table ignores it), its route (``table`` or ``mapper``) and, where the label is a Matterport raw
    category mapped to a class, whether the class is outside its truth (``across_meanings``; None where
    there is no truth or no class)."""
    from beliefscene.core.errors import Issues
    from beliefscene.io.registry import load_any
    from beliefscene.ontology.resolve import resolve_labels

    out: list[dict[str, Any]] = []
    for path in paths:
        scene = load_any(path, Issues())
        resolved, matches = resolve_labels(scene, vocabulary, source=path)
        found: dict[str, LabelMatch] = {m.label: m for m in matches}
        seen: dict[str, dict[str, Any]] = {}
        for before, after in zip(scene.rooms, resolved.rooms, strict=True):
            for o, r in zip(before.objects, after.objects, strict=True):
                raw = o.raw_label or o.label
                if raw in seen:
                    seen[raw]["objects"] += 1
                    continue
                match = found.get(o.label)
                known = lookup_label(o.label)
                route = "mapper" if match is not None else ("table" if known is not None else "none")
                target = r.label if route == "mapper" or known not in (None, "-") else known
                right = categories.get(raw)
                across = None if right is None or target in (OTHER, "-", None) else target not in right
                seen[raw] = {
                    "building": path.name, "label": raw, "class": target,
                    "route": route, "similarity": round(match.similarity, 3) if match else None,
                    "reason": match.reason if match else "", "across_meanings": across, "objects": 1,
                }  # fmt: skip
        out += sorted(seen.values(), key=lambda e: (e["route"], e["label"]))
    return out


def _line(entry: Mapping[str, Any]) -> str:
    flag = "  <-- across meanings" if entry["across_meanings"] else ""
    detail = f" {entry['similarity']:.2f}" if entry["similarity"] is not None else ""
    reason = f" ({entry['reason']})" if entry["reason"] else ""
    return f"    {entry['label']!r} -> {entry['class']} [{entry['route']}{detail}]{reason} x{entry['objects']}{flag}"


def _print_scores(title: str, result: Mapping[str, Any]) -> None:
    print(title)
    for part, scores in result.items():
        for weighting, entry in scores.items():
            counts = f"{entry['mapped']} mapped, {entry['with_a_class']} with a class"
            print(f"  {part:>3} {weighting:>9}: precision {entry['precision']}, coverage {entry['coverage']}, "
                  f"other kept {entry['other_kept']} ({counts})")  # fmt: skip


def print_choices(
    vocabulary: OpenVocabulary,
    rows: Sequence[Row],
    parsed: Mapping[str, ParsedLabel],
    sims: Mapping[str, Sequence[float]],
    on: str,
) -> None:
    """The numbers chosen on half ``on`` and on the other half, each scored on both and on the free-form phrases."""
    phrases = read_phrases() if PHRASES.is_file() else []
    shipped = {n: getattr(vocabulary, n) for n in GRID}
    for name in (on, "B" if on == "A" else "A"):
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


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tsv", type=Path, default=TSV)
    parser.add_argument("--data", type=Path, default=DATA, help="folder of gibson3dsg/ and mp3d/ (buildings)")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--choose-on", choices=("A", "B"), help="only print the numbers chosen on this half")
    args = parser.parse_args(argv)
    if not args.tsv.is_file():
        print(f"{args.tsv} not found: nothing measured")
        return 0
    vocabulary = OpenVocabulary(cache=None)
    if not vocabulary.available:
        print("the embedding extra is not installed", file=sys.stderr)
        return 1
    rows = read_categories(args.tsv)
    parsed, sims = embedded(vocabulary, rows)
    if args.choose_on:
        print_choices(vocabulary, rows, parsed, sims, args.choose_on)
        return 0
    matches = {label: vocabulary.decide(parsed[label], sims) for label, _, _ in rows}
    targets = {label: match.target for label, match in matches.items()}
    shipped = by_half(rows, targets)
    parts = by_half(read_categories(args.tsv, parts_as_other=True), targets)
    unknown = by_half([r for r in rows if lookup_label(r[0]) is None], targets)
    both_ways: dict[str, Any] = {}
    for name in "AB":
        numbers = choose(vocabulary, parsed, sims, [r for r in rows if half(r[0]) == name])
        if numbers is None:
            both_ways[f"chosen_on_{name}"] = None
            continue
        chosen_targets = targets_of(with_numbers(vocabulary, numbers), rows, parsed, sims)
        both_ways[f"chosen_on_{name}"] = {"numbers": numbers, **by_half(rows, chosen_targets)}
    numbers = {n: getattr(vocabulary, n) for n in GRID}
    wrong = sorted(((count, label, targets[label], sorted(right), half(label)) for label, count, right in rows
                    if targets[label] != OTHER and targets[label] not in right), reverse=True)  # fmt: skip
    missed = [(count, label, matches[label], sorted(right)) for label, count, right in rows
              if OTHER not in right and targets[label] not in right]  # fmt: skip
    missed.sort(key=lambda x: (-x[0], x[1]))
    report: dict[str, Any] = {
        "source": str(args.tsv),
        "categories": len(rows),
        "halves": {name: sum(half(r[0]) == name for r in rows) for name in "AB"},
        "split": "A: the first byte of sha256(raw label) is even; B: odd",
        "numbers": numbers,
        "choice": f"the most label coverage with label and instance precision >= {CHOICE_PRECISION} on the half",
        "scores": shipped,
        "parts_as_other": parts,
        "outside_the_table": unknown,
        "both_ways": both_ways,
        "previous": PREVIOUS,
        "free_form": free_form_scores(vocabulary, read_phrases()) if PHRASES.is_file() else None,
        "wrong": [
            {"label": label, "mapped": target, "right": right, "instances": count, "half": h}
            for count, label, target, right, h in wrong
        ],
        "missed_by_instances": [
            {"label": label, "right": right, "instances": count, "nearest": m.nearest, "reason": m.reason}
            for count, label, m, right in missed[:60]
        ],
    }
    _print_scores(f"numbers {numbers} (chosen on A):", shipped)
    _print_scores("parts counted 'other':", parts)
    _print_scores("only the categories the synonym table does not know (what the mapper sees in a run):", unknown)
    for name, entry in both_ways.items():
        if entry is None:
            print(f"{name}: no numbers reach precision {CHOICE_PRECISION}")
        else:
            held = "B" if name.endswith("A") else "A"
            print(f"{name} {entry['numbers']}: held-out {held} labels {entry[held]['labels']['precision']}/"
                  f"{entry[held]['labels']['coverage']}, instances {entry[held]['instances']['precision']}/"
                  f"{entry[held]['instances']['coverage']} (precision/coverage)")  # fmt: skip
    if report["free_form"]:
        print(f"free-form phrases: {report['free_form']}")
    print(f"wrong mappings ({len(wrong)}):")
    for count, label, target, right, h in wrong:
        print(f"  {label!r} -> {target} (right: {', '.join(right)}; {count} instances; half {h})")
    buildings = [args.data / b for b in BUILDINGS]
    if all(p.is_file() for p in buildings):
        categories = {label: right for label, _, right in rows}
        entries = building_labels(buildings, OpenVocabulary(cache=None), categories)
        report["validation_buildings"] = entries
        print("validation buildings: every distinct raw label -> class [route]")
        for name in dict.fromkeys(e["building"] for e in entries):
            print(f"  {name}")
            for entry in (e for e in entries if e["building"] == name):
                print(_line(entry))
        across = [e for e in entries if e["across_meanings"]]
        print(f"  across meanings: {len(across)}" + "".join(f"\n{_line(e)}" for e in across))
    else:
        report["validation_buildings"] = None
        print(f"validation buildings: not all of {', '.join(BUILDINGS)} under {args.data}; skipped")
    atomic_write_json(args.out, report)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
