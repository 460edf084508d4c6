"""Reading a search target: the class a label stands for and how (synonym table, open vocabulary, the
annotated object type of an ``other`` target), and why nothing reads a label (``unread_reason``)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from beliefscene.core.classes import OPENINGS
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.labels import CLASSES, OTHER, lookup_label, map_label

NOT_TARGETS = OPENINGS
"""Structure (``classes.OPENINGS``), not objects a robot is sent to find."""


def unread_reason(label: str) -> str | None:
    """Why no class, annotated object type or meaning reads ``label`` (a label of the ``other`` class), or
    None when one does: a part of the building the label table ignores (``wall``, ``floor``), or a label
    no annotated object type fits (``submarine``, ``xqzzv``)."""
    if lookup_label(label.strip()) == "-":
        return "a part of the building, not an object (the label table ignores it)"
    from beliefscene.ontology.annotations import match_object_type

    if match_object_type(label.strip()) is None:
        return "no class, annotated object type or meaning matches it"
    return None


@dataclass(frozen=True)
class TargetReading:
    """How a target label was read: ``target_class`` (a class or ``other``), ``via`` "synonym" (the label
    table) or "open-vocabulary" (nearest class by meaning, ``similarity`` its cosine similarity, also for
    ``other``), and for ``other`` the ProcTHOR ``annotation_type`` whose placements give the room weights
    (None when none fits)."""

    label: str
    target_class: str
    via: str
    similarity: float | None = None
    annotation_type: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """``plan.json``'s ``target_reading``."""
        similarity = None if self.similarity is None else round(self.similarity, 4)
        return {"label": self.label, "class": self.target_class, "via": self.via, "similarity": similarity,
                "annotation_type": self.annotation_type}  # fmt: skip


def read_target(label: str) -> TargetReading:
    """The class a target label stands for and how: the synonym table, then the open vocabulary (``other``
    for an everyday thing outside the classes, with its annotated object type); one clear error for a label
    that means nothing to either."""
    text = label.strip()
    if not any(ch.isalpha() for ch in text):
        raise BeliefSceneError(f"unknown target {label!r}: not a word")
    mapped = map_label(text)
    if mapped is not None:
        reading = TargetReading(label, _check_target(label, mapped), "synonym")
    else:
        from beliefscene.ontology.vocabulary import OpenVocabulary

        vocabulary = OpenVocabulary()
        match = vocabulary.match(text) if vocabulary.available else None
        if match is None:
            raise BeliefSceneError(
                f"unknown target {label!r}: not one of the {len(CLASSES)} classes or their synonyms "
                "(install the embedding extra for open-vocabulary targets)"
            )
        reading = TargetReading(label, _check_target(label, match.target), "open-vocabulary", match.similarity)
    if reading.target_class != OTHER:
        return reading
    from beliefscene.ontology.annotations import match_object_type

    return replace(reading, annotation_type=match_object_type(text))


def target_class(label: str) -> str:
    """The class a target label stands for (``read_target``)."""
    return read_target(label).target_class


def _check_target(label: str, mapped: str) -> str:
    if mapped in NOT_TARGETS:
        raise BeliefSceneError(f"target {label!r} is a {mapped}: structure, not an object to search for")
    return mapped
