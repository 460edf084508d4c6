"""A JSON cache of provider answers, keyed by a hash of (provider, model, prompt), written atomically.

Every answer is stored as soon as it arrives, so an interrupted build resumes without repeating
the queries it already made. The file is untrusted: read with the safe reader up to ``CACHE_MAX_BYTES``,
invalid entries dropped; a damaged file is one warning and is rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from pathlib import Path
from typing import Any

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning
from beliefscene.core.files import atomic_write_text, read_json, user_cache_path

CACHE_FORMAT = "beliefscene.ontology-cache/1"
CACHE_MAX_BYTES = 64_000_000
"""Largest ontology cache file read (bytes); a larger one is rebuilt."""


def _valid(value: Any) -> bool:
    """A list of finite numbers (not booleans)."""
    return isinstance(value, list) and all(type(v) in (int, float) and math.isfinite(v) for v in value)


def default_cache_path() -> Path:
    """``$XDG_CACHE_HOME/beliefscene/ontology-cache.json`` (default ``~/.cache/...``)."""
    return user_cache_path("ontology-cache.json")


def cache_key(provider: str, model: str, prompt: str) -> str:
    """SHA-256 of the provider name, the model and the exact prompt text."""
    return hashlib.sha256(json.dumps([provider, model, prompt]).encode("utf-8")).hexdigest()


class QueryCache:
    """Answers (lists of floats) by key; ``path=None`` keeps them in memory only."""

    def __init__(self, path: str | Path | None = None):
        self.path = Path(path) if path is not None else None
        self.entries: dict[str, list[float]] = self._read() if self.path is not None else {}
        self.hits = 0
        self.misses = 0

    def _read(self) -> dict[str, list[float]]:
        """The valid entries of the file (a list of finite numbers under a text key); a damaged file
        (unreadable, foreign, above ``CACHE_MAX_BYTES``, invalid entries) is one warning, and the next
        ``put`` writes it anew with the valid entries only."""
        assert self.path is not None
        if not self.path.exists():
            return {}
        try:
            data = read_json(self.path, "ontology cache", CACHE_MAX_BYTES)
        except BeliefSceneError as error:
            warnings.warn(f"{error} (unreadable ontology cache; rebuilt)", BeliefSceneWarning, stacklevel=3)
            return {}
        if (
            not isinstance(data, dict)
            or data.get("format") != CACHE_FORMAT
            or not isinstance(data.get("entries"), dict)
        ):
            message = f"{self.path}: not a {CACHE_FORMAT} file (unreadable ontology cache; rebuilt)"
            warnings.warn(message, BeliefSceneWarning, stacklevel=3)
            return {}
        entries = {key: [float(x) for x in value] for key, value in data["entries"].items() if _valid(value)}
        if len(entries) < len(data["entries"]):
            dropped = len(data["entries"]) - len(entries)
            message = f"{self.path}: dropped {dropped} invalid ontology cache entries (not lists of finite numbers)"
            warnings.warn(message, BeliefSceneWarning, stacklevel=3)
        return entries

    def get(self, key: str) -> list[float] | None:
        """The cached answer, or None (counts hits and misses)."""
        value = self.entries.get(key)
        if value is None:
            self.misses += 1
        else:
            self.hits += 1
        return value

    def put(self, key: str, value: list[float]) -> None:
        """Store an answer and write the file at once."""
        self.entries[key] = [float(x) for x in value]
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            text = json.dumps({"format": CACHE_FORMAT, "entries": self.entries}) + "\n"
            atomic_write_text(self.path, text, staged=False)
