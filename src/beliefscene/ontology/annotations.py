"""A provider of Omega written by people: ProcTHOR's placement annotations of AI2-THOR objects.

``resources/procthor/placement.tsv`` (derived by ``beliefscene lab derive-procthor-table``; Apache-2.0,
licence and notice beside it) gives 24 of the 35 classes a weight in [0, 1] in four room types:
kitchen, living room, bedroom, bathroom. Other room types are a fixed, hand-written mixture of
these four (``ROOM_MIX``: a toilet is a bathroom, a TV room a living room, a dining room half a
kitchen and half a living room); room types without a sensible analogue (garage, gym, office, ...)
and the classes the table lacks are unknown. Unknown cells are ``NaN`` for the weighted ensemble
and ``NEUTRAL`` in a stand-alone Omega.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from importlib import resources

import numpy as np

from beliefscene.core.labels import CLASSES
from beliefscene.ontology.core import NEUTRAL
from beliefscene.ontology.scores import standard_z

TABLE = "resources/procthor/placement.tsv"
TABLE_ROOMS: tuple[str, ...] = ("kitchen", "living_room", "bedroom", "bathroom")

ROOM_MIX: dict[str, dict[str, float]] = {
    "bathroom": {"bathroom": 1.0}, "toilet": {"bathroom": 1.0}, "bedroom": {"bedroom": 1.0},
    "kitchen": {"kitchen": 1.0}, "dining_room": {"kitchen": 0.5, "living_room": 0.5},
    "living_room": {"living_room": 1.0}, "family_room": {"living_room": 1.0}, "tv_room": {"living_room": 1.0},
    "lounge": {"living_room": 1.0}, "rec_room": {"living_room": 1.0},
}  # fmt: skip
"""Ontology room type -> weights of ProcTHOR's four room types (written by hand, not fitted)."""

UNKNOWN = -1.0
"""Raw score of a cell the annotations say nothing about (the query cache stores plain numbers)."""


def _weight_rows(table: str, first: int) -> tuple[tuple[str, ...], np.ndarray]:
    """(column ``first - 1`` of every row, ``[rows, 4]`` weights from column ``first`` on, in the order of
    ``TABLE_ROOMS``) of a shipped tab-separated table (``#`` lines are comments, the first row the header)."""
    text = resources.files("beliefscene").joinpath(table).read_text("utf-8")
    rows = [line.split("\t") for line in text.splitlines() if line and not line.startswith("#")]
    header, body = rows[0], rows[1:]
    columns = slice(first, first + len(TABLE_ROOMS))
    assert tuple(header[columns]) == TABLE_ROOMS, f"{table}: unexpected header {header}"
    names = tuple(r[first - 1] for r in body)
    return names, np.array([[float(v) for v in r[columns]] for r in body], dtype=np.float64)


@lru_cache(maxsize=1)
def placement_table() -> tuple[tuple[str, ...], np.ndarray]:
    """(classes, ``[classes, 4]`` weights in the order of ``TABLE_ROOMS``) of the shipped table (read once,
    read-only)."""
    names, weights = _weight_rows(TABLE, 1)
    weights.flags.writeable = False
    return names, weights


def mixed_weights(weights: np.ndarray, room: str) -> np.ndarray | None:
    """The weights ``[...]`` of an ontology room type, mixed by ``ROOM_MIX`` from weights ``[..., 4]`` of the
    four annotated room types; None for a room type without a mix."""
    mix = ROOM_MIX.get(room)
    if mix is None:
        return None
    return np.asarray(sum(share * weights[..., TABLE_ROOMS.index(t)] for t, share in mix.items()), np.float64)


class TableProvider:
    """A provider whose raw scores are already presence values in [0, 1] (``UNKNOWN``: no answer)."""

    @staticmethod
    def _known(raw: np.ndarray) -> np.ndarray:
        raw = np.asarray(raw, dtype=np.float64)
        return np.where(raw < 0, np.nan, raw)

    def calibrate(self, raw: np.ndarray) -> np.ndarray:
        known = self._known(raw)
        return np.where(np.isnan(known), NEUTRAL, known)

    def zscore(self, raw: np.ndarray) -> np.ndarray:
        return standard_z(self._known(raw))


class AnnotationProvider(TableProvider):
    """Omega from ProcTHOR's people-written placement annotations (no model, instantaneous)."""

    name = "procthor"
    model = "allenai/procthor placement-annotations @ 53d5bd4c (24 classes, 4 room types)"
    prompt = "annotated room weight (0-2) / 2, rooms mixed by ROOM_MIX"

    def __init__(self) -> None:
        classes, weights = placement_table()
        self._index = {name: i for i, name in enumerate(classes)}
        self._weights = weights

    def query_text(self, room: str, classes: Sequence[str]) -> str:
        return f"{TABLE}|{room}|" + "|".join(classes)

    def score(self, room: str, classes: Sequence[str]) -> list[float]:
        """The room's weight of every class, or ``UNKNOWN``."""
        row = mixed_weights(self._weights, room)
        if row is None:
            return [UNKNOWN] * len(classes)
        return [float(row[self._index[c]]) if c in self._index else UNKNOWN for c in classes]


OBJECTS_TABLE = "resources/procthor/objects.tsv"
MATCH_THRESHOLD = 0.6
"""Least cosine similarity (``ontology.vocabulary``'s sentence model) of a label to an object type's words
for the label to take that type's room weights, when no type's words equal the label."""


@lru_cache(maxsize=1)
def object_table() -> dict[str, np.ndarray]:
    """Object type in words (``teddy bear``) -> ``[4]`` room weights in the order of ``TABLE_ROOMS`` (read
    once: the search matches a label and then reads its weights)."""
    names, weights = _weight_rows(OBJECTS_TABLE, 2)
    weights.flags.writeable = False
    return dict(zip(names, weights, strict=True))


def _plain(text: str) -> str:
    """Lower-case letters only, a plural's last ``s`` dropped: ``Key chains`` -> ``keychain``."""
    letters = "".join(ch for ch in text.lower() if ch.isalpha())
    return letters[:-1] if letters.endswith("s") and not letters.endswith("ss") else letters


def match_object_type(label: str) -> str | None:
    """The annotated object type (in words) a label outside the classes stands for: the type whose words
    equal it (spaces, case and a plural aside), else the nearest type by meaning when its similarity is at
    least ``MATCH_THRESHOLD``; None when no type fits (or the embedding extra is missing)."""
    table = object_table()
    plain = {_plain(name): name for name in table}
    if (exact := plain.get(_plain(label))) is not None:
        return exact
    from beliefscene.ontology.vocabulary import OpenVocabulary

    vocabulary = OpenVocabulary(classes=tuple(name.replace(" ", "_") for name in table))
    values = vocabulary.similarities([label]).get(label)
    if not values:
        return None
    best = int(np.argmax(values[: len(table)]))
    return list(table)[best] if values[best] >= MATCH_THRESHOLD else None


def weight_to_presence(omega_rows: Sequence[str], omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The map from an annotated room weight to a presence probability, read off the shipped ontology:
    for each weight level of ``placement.tsv`` (0, 0.5, 1) the mean Omega of the (class, room) pairs the
    annotations give that weight (``omega`` ``[rooms, classes]`` aligned to ``CLASSES``, its rows named by
    ``omega_rows``). Returns (levels, probabilities), increasing, for ``np.interp``."""
    classes, weights = placement_table()
    pairs: dict[float, list[float]] = {}
    for i, name in enumerate(classes):
        for j, room in enumerate(TABLE_ROOMS):
            if name in CLASSES and room in omega_rows:
                value = omega[list(omega_rows).index(room), CLASSES.index(name)]
                pairs.setdefault(float(weights[i, j]), []).append(float(value))
    levels = np.array(sorted(pairs), np.float64)
    means = np.maximum.accumulate(np.array([np.mean(pairs[w]) for w in levels], np.float64))
    return levels, means
