"""User-facing errors and warnings: one clear line naming the file and the problem; user-provided text in
them is escaped (``escape``), so a label such as ``"a\nerror: fake"`` cannot forge a line of the log."""

from __future__ import annotations

import unicodedata
import warnings
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

_BIDI = frozenset("\u061c\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
"""Bidirectional controls, which reorder the text shown around them."""


def listed(items: Sequence[str], shown: int = 8) -> str:
    """``a, b, c`` for a message: the first ``shown`` items, then ``and N more``."""
    more = f" and {len(items) - shown} more" if len(items) > shown else ""
    return ", ".join(items[:shown]) + more


def _escaped(ch: str) -> str:
    """One character, or its escape (``\\n``, ``\\x1b``, ``\\u2028``) when it is a control character."""
    if ch in _BIDI or unicodedata.category(ch) in ("Cc", "Zl", "Zp"):
        return repr(ch)[1:-1]
    return ch


def escape(text: str) -> str:
    """``text`` with its control characters (C0, DEL, C1, line and paragraph separators, bidi controls)
    escaped as Python's ``repr`` writes them; everything else (backslashes, accents) is unchanged, so
    escaping twice changes nothing. Use it on every user-provided string that is printed."""
    return "".join(_escaped(ch) for ch in text) if not text.isprintable() else text


class BeliefSceneError(Exception):
    """An error caused by bad input or configuration; the CLI prints it as one line (user text escaped)."""

    def __init__(self, message: str, path: str | Path | None = None, where: str | None = None):
        self.path = str(path) if path is not None else None
        self.where = where
        prefix = ""
        if self.path:
            prefix = f"{self.path}"
            if where:
                prefix += f" ({where})"
            prefix += ": "
        super().__init__(escape(prefix + message))


class BeliefSceneWarning(UserWarning):
    """A problem that was skipped (e.g. one bad object during a long dataset build); its text is escaped."""

    def __str__(self) -> str:
        return escape(super().__str__())


WARNINGS_PER_KIND = 5
"""Problems of one kind warned one by one (``Issues.report``); the rest are counted in the summary."""


@dataclass
class Issues:
    """Collects skip-and-warn problems during a long job and summarises them at the end."""

    strict: bool = False
    counts: Counter[str] = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)
    unknown_labels: Counter[str] = field(default_factory=Counter)

    def report(self, kind: str, message: str, path: str | Path | None = None, where: str | None = None) -> None:
        """Record one problem; raise it instead when ``strict``. The first ``WARNINGS_PER_KIND`` problems of
        a kind are warned one by one, then one line says the rest are only counted (``summary``)."""
        error = BeliefSceneError(message, path, where)
        if self.strict:
            raise error
        self.counts[kind] += 1
        self.examples.setdefault(kind, str(error))
        if self.counts[kind] <= WARNINGS_PER_KIND:
            warnings.warn(str(error), BeliefSceneWarning, stacklevel=2)
        elif self.counts[kind] == WARNINGS_PER_KIND + 1:
            more = f"more than {WARNINGS_PER_KIND} problems of the kind '{kind}'; the rest are counted, not shown"
            warnings.warn(f"{path}: {more}" if path else more, BeliefSceneWarning, stacklevel=2)

    def summary(self) -> str:
        """One line per kind of problem (count and first example), then the unknown labels."""
        lines = [f"skipped {n} x {kind} (first: {self.examples[kind]})" for kind, n in self.counts.items()]
        if self.unknown_labels:
            lines.append(self.unknown_labels_line())
        return "\n".join(lines)

    def unknown_labels_line(self) -> str:
        """The unknown labels kept, most frequent first (with counts)."""
        top = ", ".join(f"{escape(label)} ({n})" for label, n in self.unknown_labels.most_common(8))
        total = sum(self.unknown_labels.values())
        return f"kept {total} objects with unknown labels (ignored by the model): {top}"
