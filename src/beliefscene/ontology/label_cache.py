"""The label cache file of ``OpenVocabulary``: similarities of embedded phrases, per cache key.

``$XDG_CACHE_HOME/beliefscene/label-cache.json`` (``default_cache_path``) holds ``{"format": CACHE_FORMAT,
"entries": {key: {phrase: similarities}}}``. It is untrusted input: read with the safe reader up to
``CACHE_MAX_BYTES``, every entry validated (``read_cache_file``), and written merged with the file's current
content under a lock, atomically, with at most ``CACHE_MAX_LABELS`` phrases (``save_cache_file``).
"""

from __future__ import annotations

import fcntl
import json
import math
from pathlib import Path
from typing import Any

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_write_text, read_json, user_cache_path
from beliefscene.core.limits import MAX_LABEL_CHARS, label_problem

__all__ = [
    "CACHE_FORMAT",
    "CACHE_MAX_BYTES",
    "CACHE_MAX_LABELS",
    "Entries",
    "default_cache_path",
    "read_cache_file",
    "save_cache_file",
]

CACHE_FORMAT = "beliefscene.label-cache/1"

CACHE_MAX_BYTES = 8_000_000
"""Largest label cache file read (bytes); a larger one is ignored with a warning and rewritten small."""

CACHE_MAX_LABELS = 5_000
"""Most phrases a written cache holds, over all its keys (about 3.8 MB at 36 similarities a phrase, read
in 0.3-0.5 s)."""

_SLACK = 1e-6
"""Rounding allowed beyond [-1, 1] in a cached cosine similarity."""

Entries = dict[str, dict[str, list[float]]]
"""A label cache's content: cache key -> phrase -> similarities (one per class, then the nearest
non-class prototype)."""


def default_cache_path() -> Path:
    """``$XDG_CACHE_HOME/beliefscene/label-cache.json`` (default ``~/.cache/...``)."""
    return user_cache_path("label-cache.json")


def _valid_similarities(values: Any, size: int | None) -> bool:
    """A list of ``size`` (None: two or more) finite numbers in [-1, 1] (not strings, not booleans)."""
    if not isinstance(values, list) or (len(values) != size if size is not None else len(values) < 2):
        return False
    return all(type(v) in (int, float) and math.isfinite(v) and abs(v) <= 1 + _SLACK for v in values)


def _valid_entries(entries: Any, size: int | None) -> tuple[dict[str, list[float]], int]:
    """The valid ``label -> similarities`` pairs of one cache key, and how many were dropped."""
    if not isinstance(entries, dict):
        return {}, 1
    kept = {label: [float(v) for v in values] for label, values in entries.items()
            if isinstance(label, str) and label and label_problem(label) is None
            and _valid_similarities(values, size)}  # fmt: skip
    return kept, len(entries) - len(kept)


def read_cache_file(path: Path, key: str, size: int) -> tuple[Entries, str | None]:
    """The valid entries of a label cache file (``size`` similarities a label under ``key``, any
    two or more under other keys) and the problem to warn about (None: none). A missing file is
    empty; an unreadable, foreign or too large one (``CACHE_MAX_BYTES``) is empty with a problem."""
    if not path.exists():
        return {}, None
    try:
        data = read_json(path, "label cache", CACHE_MAX_BYTES)
    except BeliefSceneError as error:
        return {}, f"{error} (unreadable label cache; ignored)"
    if not isinstance(data, dict) or data.get("format") != CACHE_FORMAT or not isinstance(data.get("entries"), dict):
        return {}, f"{path}: not a {CACHE_FORMAT} file (unreadable label cache; ignored)"
    entries: Entries = {}
    dropped = 0
    for name, values in data["entries"].items():
        entries[name], bad = _valid_entries(values, size if name == key else None)
        dropped += bad
    if not dropped:
        return entries, None
    rule = f"{size} finite numbers in [-1, 1] a label; labels of at most {MAX_LABEL_CHARS} characters, no controls"
    return entries, f"{path}: dropped {dropped} invalid label cache entries ({rule}); the cache is rewritten"


def _capped(entries: Entries, key: str) -> Entries:
    """At most ``CACHE_MAX_LABELS`` labels in all: the newest of ``key`` first, then the other keys'."""
    room = CACHE_MAX_LABELS
    kept: Entries = {}
    for name in [key, *(other for other in entries if other != key)]:
        labels = list(entries.get(name, {}).items())
        chosen = labels[max(0, len(labels) - room) :] if name == key else labels[:room]
        if chosen:
            kept[name] = dict(chosen)
        room -= len(chosen)
    return kept


def save_cache_file(
    path: Path, key: str, size: int, labels: dict[str, list[float]], drop: frozenset[str] = frozenset()
) -> None:
    """Merge ``labels`` (under ``key``; only those that pass ``label_problem``) into the cache file, less
    the labels ``drop`` of ``key``, and write it atomically (never staged: the cache is no output of a run),
    holding an exclusive ``fcntl.flock`` on ``NAME.lock`` beside it, so concurrent runs keep every label.
    Raises OSError or BeliefSceneError when the folder cannot be written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        entries, _problem = read_cache_file(path, key, size)  # the reader of the run warned already
        fresh = {label: values for label, values in labels.items() if label_problem(label) is None}
        merged = {**entries.get(key, {}), **fresh}
        entries[key] = {label: values for label, values in merged.items() if label not in drop}
        text = json.dumps({"format": CACHE_FORMAT, "entries": _capped(entries, key)}) + "\n"
        atomic_write_text(path, text, staged=False)
