"""A scene's labels the synonym table does not know, mapped by meaning (``resolve_labels``) and reported.

The mapping itself is ``ontology.vocabulary.OpenVocabulary``; this module applies it to a scene's objects
and blind nodes, keeping each raw label, and words the run's report (``report_lines``).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from beliefscene.core.errors import BeliefSceneWarning
from beliefscene.core.labels import OTHER, lookup_label
from beliefscene.core.scene import SceneGraph
from beliefscene.ontology.vocabulary import LabelMatch, OpenVocabulary

__all__ = ["report_lines", "resolve_labels", "unknown_labels"]

_EXTRA = "pip install 'beliefscene[embedding]'"


def _warn_missing(source: str | Path | None) -> None:
    where = f"{source}: " if source is not None else ""
    message = (
        f"{where}labels outside the synonym table are ignored: mapping them by meaning needs the "
        f"embedding model ({_EXTRA})"
    )
    warnings.warn(message, BeliefSceneWarning, stacklevel=3)


def unknown_labels(scene: SceneGraph) -> list[str]:
    """Labels of the scene's objects and blind nodes that the synonym table does not know, in order."""
    labels = [o.label for room in scene.rooms for o in room.objects]
    labels += [b.label for room in scene.rooms for b in room.blind]
    return [label for label in dict.fromkeys(labels) if lookup_label(label) is None and label != OTHER]


def resolve_labels(
    scene: SceneGraph, vocabulary: OpenVocabulary | None = None, source: str | Path | None = None
) -> tuple[SceneGraph, list[LabelMatch]]:
    """A new scene whose unknown labels are mapped by meaning, and the matches made (each label once).

    A mapped object or blind node gets ``label = class`` (``OTHER`` below the rule), ``raw_label`` =
    the label as given and ``class_similarity``; scene JSON writes it back as ``label`` (as given),
    ``class`` and ``class_similarity``. Blind nodes whose label the table deliberately ignores (``-``,
    e.g. "light") become ``OTHER`` too, so every blind node is placed. Without the embedding model
    (``vocabulary.available`` False) the scene comes back unchanged with one warning.
    """
    vocabulary = vocabulary if vocabulary is not None else OpenVocabulary()
    labels = unknown_labels(scene)
    ignored_blind = any(lookup_label(b.label) == "-" for room in scene.rooms for b in room.blind)
    if not labels and not ignored_blind:
        return scene, []
    if not vocabulary.available:
        if labels:
            _warn_missing(source)
        return scene, []
    matches = vocabulary.match_many(labels)
    rooms = []
    for room in scene.rooms:
        objects = tuple(
            replace(o, label=m.target, raw_label=o.label, class_similarity=round(m.similarity, 4))
            if (m := matches.get(o.label)) is not None
            else o
            for o in room.objects
        )
        blind = []
        for b in room.blind:
            if (m := matches.get(b.label)) is not None:
                blind.append(replace(b, label=m.target, raw_label=b.label, class_similarity=round(m.similarity, 4)))
            elif lookup_label(b.label) == "-":
                blind.append(replace(b, label=OTHER, raw_label=b.label))
            else:
                blind.append(b)
        rooms.append(replace(room, objects=objects, blind=tuple(blind)))
    return replace(scene, rooms=tuple(rooms)), list(matches.values())


def report_lines(matches: Sequence[LabelMatch]) -> list[str]:
    """The run's report: one line per label mapped by meaning, mapped ones first."""
    if not matches:
        return []
    ordered = sorted(matches, key=lambda m: (not m.mapped, -m.similarity, m.label))
    head = f"{len(matches)} labels outside the synonym table, mapped by meaning (--strict-labels turns it off):"
    return [head, *(f"  {m.line()}" for m in ordered)]
