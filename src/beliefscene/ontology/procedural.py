"""A provider of Omega from the procedural world's furnishing rules (``sources.procedural``).

The generator's rules (which rooms get a bed, a sink, a sofa, and how often) are written by hand
from commonsense and published figures, with ProcTHOR's annotations for flags; none is fitted to a
real building. Omega[t, c] is the share of generated rooms of type t that hold at least one object
of class c, over ``BUILDINGS`` plain (not domain-randomised: every object annotated) buildings of
seed ``SEED`` (800: a few dozen rooms of each type the rarer kinds bring); about 10 s on one core,
computed once per process. Room types the generator does not
make take the row of a close analogue (``ANALOGUES``, written by hand) or are unknown. Unknown cells
are ``NaN`` for the weighted ensemble and ``NEUTRAL`` in a stand-alone Omega.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from functools import lru_cache
from importlib import resources
from importlib.resources.abc import Traversable

import numpy as np

from beliefscene.core.labels import CLASSES
from beliefscene.ontology.annotations import UNKNOWN, TableProvider
from beliefscene.ontology.core import cooccurrence_ontology, scene_room_counts

BUILDINGS = 800
SEED = 123

ANALOGUES: dict[str, str] = {
    "family_room": "living_room", "tv_room": "living_room", "rec_room": "lounge", "utility_room": "laundry_room",
}  # fmt: skip
"""Ontology room type the generator does not make -> the generated type whose row it takes."""


@lru_cache(maxsize=1)
def rules_digest() -> str:
    """First 12 hex digits of the SHA-256 of the generator's source files: names the rules in the
    provenance and in the query cache's key, so changed rules are asked afresh."""
    digest = hashlib.sha256()
    for source in _python_sources(resources.files("beliefscene.procedural")):
        digest.update(source.read_bytes())
    return digest.hexdigest()[:12]


def _python_sources(folder: Traversable) -> list[Traversable]:
    """The ``.py`` files of a package folder and its sub-packages, in a fixed (name) order."""
    found: list[Traversable] = []
    for entry in sorted(folder.iterdir(), key=lambda f: f.name):
        if entry.is_dir() and entry.name != "__pycache__":
            found.extend(_python_sources(entry))
        elif entry.name.endswith(".py"):
            found.append(entry)
    return found


@lru_cache(maxsize=2)
def presence_table(buildings: int = BUILDINGS, seed: int = SEED) -> dict[str, np.ndarray]:
    """Generated room type -> share ``[C]`` (``labels.CLASSES`` order) of its rooms holding each class."""
    from beliefscene.procedural import generate_buildings

    types: list[str | None] = []
    counts: list[np.ndarray] = []
    for building in generate_buildings(buildings, seed=seed):
        room_types, room_counts = scene_room_counts(building)  # [rooms], [rooms, C]
        types.extend(room_types)
        counts.append(room_counts)
    shares = cooccurrence_ontology(types, np.concatenate(counts), CLASSES)
    return dict(zip(shares.rooms, shares.matrix, strict=True))


class ProceduralProvider(TableProvider):
    """Omega from the procedural generator's furnishing rules (no model; about 10 s the first time)."""

    name = "procedural"
    prompt = "share of generated rooms of the type holding the class"

    def __init__(self, buildings: int = BUILDINGS, seed: int = SEED) -> None:
        self.buildings, self.seed = buildings, seed
        self.model = f"beliefscene.procedural rules {rules_digest()} ({buildings} buildings, seed {seed})"

    def query_text(self, room: str, classes: Sequence[str]) -> str:
        return f"procedural|{self.buildings}|{self.seed}|{room}|" + "|".join(classes)

    def score(self, room: str, classes: Sequence[str]) -> list[float]:
        """The share of generated rooms of this type holding each class, or ``UNKNOWN``."""
        table = presence_table(self.buildings, self.seed)
        row = table.get(ANALOGUES.get(room, room))
        if row is None:
            return [UNKNOWN] * len(classes)
        return [float(row[CLASSES.index(c)]) if c in CLASSES else UNKNOWN for c in classes]
