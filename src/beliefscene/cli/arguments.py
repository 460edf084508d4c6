"""The command line's text, checked once at the edge, before any work: every string argument must be
valid Unicode (no lone surrogates: undecodable bytes of the command line), hold no control characters
and stay under its length limit (``core.limits``): a path ``MAX_PATH_BYTES`` in all and
``NAME_MAX_BYTES`` a name, a target ``MAX_LABEL_CHARS``, any other text ``MAX_TEXT_ARGUMENT_CHARS``.
An input that exists but is neither a regular file nor a folder (a device such as ``/dev/zero``, a
FIFO, a socket: a reader would hang or never end) is refused here too, before any work. A bad argument
is one line ``error: --OPTION: what is wrong``."""

from __future__ import annotations

import argparse
import os
import stat
from collections.abc import Iterator

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.limits import (
    MAX_LABEL_CHARS,
    MAX_PATH_BYTES,
    MAX_TEXT_ARGUMENT_CHARS,
    NAME_MAX_BYTES,
    text_problem,
)

PATHS = frozenset({"scene", "input", "inputs", "out", "figure", "figures", "connectivity", "data", "run", "cache",
                   "ontology", "init", "model", "curve_keys", "bag_in"})  # fmt: skip
"""Arguments that name files or folders."""
LABELS = frozenset({"target"})
"""Arguments that are labels (what to find)."""
INPUTS = frozenset({"scene", "input", "inputs", "connectivity", "data", "bag_in"})
"""Arguments that name files or folders to read."""
POSITIONAL = frozenset({"scene", "input", "inputs", "source", "bag_in"})
"""Arguments given without a flag (``info``'s ``data`` too)."""


def _strings(value: object) -> Iterator[str]:
    if isinstance(value, str):
        yield value
    elif isinstance(value, list | tuple):
        for item in value:
            yield from _strings(item)


def _name(argument: str, command: str) -> str:
    if argument in POSITIONAL or (argument == "data" and command == "info"):
        return argument.upper()
    return "--" + argument.replace("_", "-")


def path_problem(text: str) -> str | None:
    """What makes ``text`` unusable as a path, or None: ``text_problem``, more than ``MAX_PATH_BYTES``
    bytes, or a name of it over ``NAME_MAX_BYTES``."""
    if problem := text_problem(text):
        return problem
    encoded = os.fsencode(text)
    if len(encoded) > MAX_PATH_BYTES:
        return f"is a path of {len(encoded)} bytes, more than the limit of {MAX_PATH_BYTES}"
    longest = max((part for part in encoded.split(b"/")), key=len)
    if len(longest) > NAME_MAX_BYTES:
        return f"holds a name of {len(longest)} bytes, more than the limit of {NAME_MAX_BYTES}"
    return None


def argument_problem(argument: str, text: str) -> str | None:
    """What makes the value ``text`` of the parsed argument ``argument`` (argparse's dest) unusable, or None."""
    if argument in PATHS:
        return path_problem(text)
    return text_problem(text, MAX_LABEL_CHARS if argument in LABELS else MAX_TEXT_ARGUMENT_CHARS)


def _special(text: str) -> bool:
    """Whether ``text`` names an existing device, FIFO or socket (through symlinks)."""
    try:
        mode = os.stat(text).st_mode
    except (OSError, ValueError):
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def check_arguments(args: argparse.Namespace) -> None:
    """Raise one BeliefSceneError for the first string argument that is not usable text (``argument_problem``)
    or the first input that is a device, FIFO or socket."""
    command = str(getattr(args, "command", ""))
    for argument, value in vars(args).items():
        for text in _strings(value):
            if problem := argument_problem(argument, text):
                raise BeliefSceneError(f"{_name(argument, command)}: {problem}")
            if argument in INPUTS and _special(text):
                problem = f"{text} is a device, FIFO or socket, not a regular file; refusing to read it"
                raise BeliefSceneError(f"{_name(argument, command)}: {problem}")
