"""The label space: 35 object classes, room types, and the synonym table that maps raw labels.

Raw labels of every source (a Matterport3D raw category such as ``kitchen#cabinet``, an mpcat40
name, a COCO name, a free-form robot label) map to a class through ``resources/synonyms.tsv``.
Lookup normalises the label (lower case, ``#``/``_``/``-`` to spaces), tries the full phrase, then
its head noun (last word). Labels that still do not match are *unknown*: kept in the scene graph,
ignored by the model and counted in reports. See ``docs/classes.md`` for why each class is here.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from functools import lru_cache
from importlib import resources

CLASSES: tuple[str, ...] = (
    # large furniture
    "bed", "nightstand", "chest_of_drawers", "cabinet", "shelf", "sofa", "chair", "stool", "bench",
    "table", "dining_table", "desk", "counter",
    # electronics and appliances
    "tv", "refrigerator", "stove", "oven", "microwave",
    # bathroom
    "sink", "toilet", "bathtub", "shower", "towel", "mirror",
    # lighting, decor and small objects
    "lamp", "plant", "vase", "book", "clock", "picture", "curtain", "cushion", "fireplace",
    # openings
    "window", "door",
)  # fmt: skip
"""The default 35 object classes; index = channel of every heatmap tensor."""

CLASS_INDEX: dict[str, int] = {name: i for i, name in enumerate(CLASSES)}

OTHER = "other"
"""The label of an object that is none of the classes (kept, with its raw label, where mapped by meaning)."""

ROOM_CODES: dict[str, str] = {
    "a": "bathroom", "b": "bedroom", "c": "closet", "d": "dining_room", "e": "entryway",
    "f": "family_room", "g": "garage", "h": "hallway", "i": "library", "j": "laundry_room",
    "k": "kitchen", "l": "living_room", "m": "meeting_room", "n": "lounge", "o": "office",
    "p": "porch", "r": "rec_room", "s": "stairs", "t": "toilet", "u": "utility_room", "v": "tv_room",
    "w": "gym", "x": "outdoor", "y": "balcony", "z": "other_room", "B": "bar", "C": "classroom",
    "D": "dining_booth", "S": "spa",
}  # fmt: skip
"""Matterport3D region codes -> room type names (``Z`` junk and ``-`` no label map to None)."""

ROOM_TYPES: tuple[str, ...] = tuple(ROOM_CODES.values())

_ROOM_SYNONYMS: dict[str, str] = {
    "living room": "living_room", "lounge": "lounge", "dining room": "dining_room",
    "family room": "family_room", "familyroom": "family_room", "tv": "tv_room", "tv room": "tv_room",
    "laundry room": "laundry_room", "laundryroom": "laundry_room", "mudroom": "laundry_room",
    "utility room": "utility_room", "utilityroom": "utility_room", "toolroom": "utility_room",
    "meeting room": "meeting_room", "conference room": "meeting_room", "foyer": "entryway",
    "lobby": "entryway", "entryway": "entryway", "corridor": "hallway", "hall": "hallway",
    "staircase": "stairs", "game room": "rec_room", "rec room": "rec_room", "workout room": "gym",
    "exercise room": "gym", "outdoor area": "outdoor", "terrace": "porch", "deck": "porch",
    "other": "other_room", "other room": "other_room", "waiting room": "lounge", "study": "office",
    "storage room": "closet", "storage": "closet", "pantry": "closet", "sauna": "spa",
    "bedroom": "bedroom", "bathroom": "bathroom", "kitchen": "kitchen", "office": "office",
    "toilet": "toilet", "closet": "closet", "garage": "garage", "classroom": "classroom",
    "library": "library", "balcony": "balcony", "porch": "porch", "bar": "bar", "gym": "gym",
}  # fmt: skip


_DROP_CHARS = re.compile(r"[;'?.,!\"]")
_QUALIFIER = re.compile(r"\s*(?:[/\\(]|\bwith\b|\bw/|\s-\s).*$")
_TRAILING = ("behind", "inside", "outside", "side", "back")
"""Position words that annotators append ("door behind", "shelf side"); dropped from the end."""


def _normalise(label: str) -> str:
    return re.sub(r"\s+", " ", re.sub(r"[#_\-/]", " ", label.strip().lower())).strip()


def label_core(label: str) -> str:
    """The label without annotator qualifiers: ``"table /w books"`` -> ``"table"``, ``"window3"`` -> ``"window"``."""
    text = _DROP_CHARS.sub("", label.strip().lower().replace("#", " "))
    core = _QUALIFIER.sub("", text).strip() or text
    words = _normalise(re.sub(r"\s*\d+$", "", core) or core).split(" ")
    while len(words) > 1 and words[-1] in _TRAILING:
        words.pop()
    return " ".join(words)


def _singular(word: str) -> str:
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        return word[:-1]
    return word


@lru_cache(maxsize=1)
def synonym_table() -> dict[str, str]:
    """The raw-label -> class table (normalised keys), read once from ``resources/synonyms.tsv``."""
    text = resources.files("beliefscene").joinpath("resources/synonyms.tsv").read_text("utf-8")
    table: dict[str, str] = {name.replace("_", " "): name for name in CLASSES}
    table.update({name: name for name in CLASSES})
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.split("\t")
        if len(fields) < 2:
            raise ValueError(f"synonyms.tsv line {number}: expected 'raw<TAB>class', got {line!r}")
        raw, target = fields[0], fields[1].strip()
        if target not in CLASS_INDEX and target != "-":
            raise ValueError(f"synonyms.tsv line {number}: {raw!r} maps to unknown class {target!r}")
        table[_normalise(raw)] = target
    return table


@lru_cache(maxsize=16384)
def lookup_label(raw: str) -> str | None:
    """The synonym-table entry of a raw label: a class name, ``"-"`` (known, ignored) or None (unknown).

    Tries, in order: the full normalised phrase; the phrase without annotator qualifiers (text after
    ``/``, ``\\``, ``(``, ``with``; trailing digits and position words); then ever shorter word
    suffixes of it (``"kitchen upper cabinet"`` -> ``"upper cabinet"`` -> ``"cabinet"``), each also
    with its last word made singular.
    """
    table = synonym_table()
    key = _normalise(raw)
    if key in table:
        return table[key]
    words = label_core(raw).split(" ")
    for start in range(len(words)):
        phrase = " ".join(words[start:])
        for candidate in (phrase, " ".join([*words[start:-1], _singular(words[-1])])):
            if candidate in table:
                return table[candidate]
    return None


def map_label(raw: str) -> str | None:
    """The class of a raw label, or None when it is unknown or explicitly ignored (``-``)."""
    target = lookup_label(raw)
    return None if target is None or target == "-" else target


def map_label_first(*raws: str | None) -> str | None:
    """The class of the first label the table knows (e.g. a raw category, then its coarse category).

    A label that is known but ignored (``-``) stops the search: ``("light", "lighting")`` -> None,
    while an unknown first label falls through to the next: ``("sofa set", "sofa")`` -> ``"sofa"``.
    """
    for raw in raws:
        if raw is None:
            continue
        target = lookup_label(raw)
        if target is not None:
            return None if target == "-" else target
    return None


def map_room_type(raw: str | None) -> str | None:
    """A room type name from a Matterport3D code, a room name or a free-form label (None if unknown)."""
    if raw is None:
        return None
    if raw in ROOM_CODES:
        return ROOM_CODES[raw]
    key = _normalise(raw)
    if key.replace(" ", "_") in ROOM_TYPES:
        return key.replace(" ", "_")
    if key in _ROOM_SYNONYMS:
        return _ROOM_SYNONYMS[key]
    first = key.split(" ")[0] if key else ""
    return _ROOM_SYNONYMS.get(first)


COCO_NAMES: frozenset[str] = frozenset({
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee", "skis",
    "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple", "sandwich",
    "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch", "potted plant", "bed",
    "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard", "cell phone", "microwave", "oven",
    "toaster", "sink", "refrigerator", "book", "clock", "vase", "scissors", "teddy bear", "hair drier", "toothbrush",
})  # fmt: skip
"""The 80 object names of COCO: the label set of common detectors and of the Gibson 3D Scene Graph."""

COCO_CLASSES: frozenset[str] = frozenset(c for name in COCO_NAMES if (c := map_label(name)) is not None)
"""The classes a COCO-named scene graph can contain at all (sink, vase, dining_table, ...; no
cabinet, curtain or lamp)."""

COCO_SHARE_OF_OPEN_LABELS = 0.16
"""Share of Matterport3D's annotated object instances (walls, floors, ceilings, doors and windows
left out) whose free-form raw category is one of the COCO names: 16.4 % of 26 665 (the counts of
Matterport3D's ``category_mapping.tsv``). How often an open-vocabulary labeller happens to say a
COCO name."""

COCO_PRIOR = 0.5
"""P(a scene graph's objects are named with COCO's names) before looking at its labels."""


def coco_labelled_probability(raw_labels: Iterable[str], prior: float = COCO_PRIOR) -> float:
    """P(the labeller names objects with COCO's 80 names | the scene's observed raw labels).

    Two hypotheses: a COCO labeller (every label is a COCO name) or an open one (each distinct label
    is a COCO name with probability ``COCO_SHARE_OF_OPEN_LABELS``). One label outside COCO rules the
    first out; each distinct COCO name multiplies its odds by 1 / 0.16. No labels: the prior.
    Labels are compared as written, up to case and spacing: ``dining_table`` (a class name) is not
    COCO's ``dining table``.
    """
    distinct = {" ".join(label.lower().split()) for label in raw_labels}
    if distinct - COCO_NAMES or prior <= 0.0:
        return 0.0
    if prior >= 1.0:
        return 1.0
    odds = prior / (1.0 - prior) * COCO_SHARE_OF_OPEN_LABELS ** -len(distinct)
    return odds / (1.0 + odds)
