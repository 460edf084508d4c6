"""User-facing errors and warnings: one clear line naming the file and the problem."""

from __future__ import annotations

import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path


class BeliefSceneError(Exception):
    """An error caused by bad input or configuration; the CLI prints it as one line."""

    def __init__(self, message: str, path: str | Path | None = None, where: str | None = None):
        self.path = str(path) if path is not None else None
        self.where = where
        prefix = ""
        if self.path:
            prefix = f"{self.path}"
            if where:
                prefix += f" ({where})"
            prefix += ": "
        super().__init__(prefix + message)


class BeliefSceneWarning(UserWarning):
    """A problem that was skipped (e.g. one bad object during a long dataset build)."""


@dataclass
class Issues:
    """Collects skip-and-warn problems during a long job and summarises them at the end."""

    strict: bool = False
    counts: Counter[str] = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)
    unknown_labels: Counter[str] = field(default_factory=Counter)

    def report(self, kind: str, message: str, path: str | Path | None = None, where: str | None = None) -> None:
        """Record one problem; raise it instead when ``strict``."""
        error = BeliefSceneError(message, path, where)
        if self.strict:
            raise error
        self.counts[kind] += 1
        self.examples.setdefault(kind, str(error))
        warnings.warn(str(error), BeliefSceneWarning, stacklevel=2)

    def summary(self) -> str:
        """One line per kind of problem (count and first example), then the unknown labels."""
        lines = [f"skipped {n} x {kind} (first: {self.examples[kind]})" for kind, n in self.counts.items()]
        if self.unknown_labels:
            lines.append(self.unknown_labels_line())
        return "\n".join(lines)

    def unknown_labels_line(self) -> str:
        """The unknown labels kept, most frequent first (with counts)."""
        top = ", ".join(f"{label} ({n})" for label, n in self.unknown_labels.most_common(8))
        total = sum(self.unknown_labels.values())
        return f"kept {total} objects with unknown labels (ignored by the model): {top}"
