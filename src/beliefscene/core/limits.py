"""The stated limits on untrusted input (files, command-line text, labels) and the checks of text.

Every limit is named in the error or warning it causes, so a user knows what to change. Files: a reader
refuses anything that is not a regular file (a device, FIFO or socket would hang it or never end) and a
file above its size limit, before reading. Text: a command-line string or a label must be valid Unicode
(no lone surrogates, which undecodable bytes of a command line become), hold no control characters and
stay under a length limit (``text_problem``); a label over ``MAX_LABEL_CHARS`` is cut (``cut_label``).
"""

from __future__ import annotations

import unicodedata
from collections.abc import Callable

MAX_INPUT_BYTES = 256_000_000
"""Largest input file read (bytes): scene JSON, ``.house``, connectivity files, Spark-DSG graphs, ``.npz``."""

MAX_ARCHIVE_BYTES = 1 << 30
"""Largest total size (bytes) that the members of an ``.npz`` declare uncompressed (the Stanford 3DSG
buildings declare 251-461 MB); a larger archive (a zip bomb) is refused before anything is inflated."""

MAX_DATA_ITEMS = 5_000_000
"""Most items (values of dicts, lists, tuples and object arrays, counted as often as they are reached) in
the pickled data of an ``.npz`` or in a YAML document: shared ("aliased") lists are counted once per
reference, so a "billion laughs" of nested references is refused before anything walks it (the real
files hold about 130 000)."""

MAX_LABEL_CHARS = 200
"""Longest label read (characters); a longer one is cut to this length with a warning (the longest of the
1659 Matterport3D categories has 37)."""

MAX_TEXT_ARGUMENT_CHARS = 1000
"""Longest command-line text that is not a path (a target, a room id, a URL)."""

MAX_PATH_BYTES = 4096
"""Longest path accepted on the command line (bytes, UTF-8; Linux's PATH_MAX)."""

NAME_MAX_BYTES = 255
"""Longest file or folder name (bytes) of the usual file systems (ext4, XFS, APFS, NTFS)."""

OUTPUT_NAME_MAX_BYTES = NAME_MAX_BYTES - 32
"""Longest output file name (bytes): room is left for the temporary name an output is written under
(``.NAME.XXXXXXXX.tmp``) and for the heatmap file named after ``predict --out`` (``STEM.heatmaps.npz``)."""


def _first(text: str, test: Callable[[str], bool]) -> int | None:
    """The index of the first character that passes ``test``, or None."""
    return next((i for i, ch in enumerate(text) if test(ch)), None)


def _is_surrogate(ch: str) -> bool:
    return "\ud800" <= ch <= "\udfff"


def _is_control(ch: str) -> bool:
    return unicodedata.category(ch) in ("Cc", "Zl", "Zp")


def text_problem(text: str, max_chars: int | None = None) -> str | None:
    """What makes ``text`` unusable, or None: a lone surrogate (not valid Unicode: undecodable bytes of a
    command line), a control character (C0, DEL, C1, line and paragraph separators) or more than
    ``max_chars`` characters."""
    if (at := _first(text, _is_surrogate)) is not None:
        return f"is not valid text: a lone surrogate {text[at]!r} at character {at} (undecodable bytes?)"
    if not text.isprintable() and (at := _first(text, _is_control)) is not None:
        return f"holds a control character {text[at]!r} at character {at}"
    if max_chars is not None and len(text) > max_chars:
        return f"is {len(text)} characters long, more than the limit of {max_chars}"
    return None


def label_problem(label: str) -> str | None:
    """``text_problem`` of a label: valid Unicode, no control characters, at most ``MAX_LABEL_CHARS``."""
    return text_problem(label, MAX_LABEL_CHARS)


def cut_label(label: str) -> str:
    """``label`` cut to ``MAX_LABEL_CHARS`` characters (unchanged when shorter)."""
    return label if len(label) <= MAX_LABEL_CHARS else label[:MAX_LABEL_CHARS]


def bounded_label(label: str) -> str:
    """``label`` cut to one character past ``MAX_LABEL_CHARS``: what a reader keeps of a raw label before
    mapping it, so the mapping stays fast and ``io.scene_json.validate_scene`` still sees the label is
    over the limit (it cuts it and warns)."""
    return label[: MAX_LABEL_CHARS + 1]
