"""A JSON cache of provider answers, keyed by a hash of (provider, model, prompt), written atomically.

Every answer is stored as soon as it arrives, so an interrupted build resumes without repeating
the queries it already made.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_write_text, user_cache_path

CACHE_FORMAT = "beliefscene.ontology-cache/1"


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
        assert self.path is not None
        if not self.path.exists():
            return {}
        try:
            data = json.loads(self.path.read_text("utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise BeliefSceneError(f"unreadable ontology cache ({exc}); delete it to start afresh", self.path) from None
        if not isinstance(data, dict) or data.get("format") != CACHE_FORMAT:
            raise BeliefSceneError(f"not a {CACHE_FORMAT} file; delete it to start afresh", self.path)
        if not isinstance(data.get("entries"), dict):
            raise BeliefSceneError(f"not a {CACHE_FORMAT} file; delete it to start afresh", self.path)
        return {str(k): [float(x) for x in v] for k, v in data["entries"].items()}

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
            atomic_write_text(self.path, json.dumps({"format": CACHE_FORMAT, "entries": self.entries}) + "\n")
