"""Checks on untrusted Spark-DSG bytes before spark_dsg's C++ decoder sees them (``docs/dsg.md``, Live mode).

The metadata of a graph, its nodes and its edges are JSON, which spark_dsg decodes and then handles
recursively (re-encoding the graph, reading the metadata): JSON nested 100 000 deep overflows the stack
and kills the process (SIGSEGV), so ``check_json_depth`` refuses such bytes before they are decoded;
``bounded_memory`` turns a declared array length of billions (a flipped bit: 18 GB and 40 s of work)
into a ``MemoryError`` at once.

The depth check reads bytes, not the format. In the binary format every JSON text is a string: the
byte ``0xdd``, a 4-byte little-endian length, then the text; in a JSON file the whole file is one text.
A control byte (``0x00``-``0x1f`` but tab, newline and carriage return) never occurs in JSON, and the
length of every string under 16 MiB holds a 0 byte, so the bytes are cut into runs at control bytes and
at every ``0xdd`` + length followed by ``[`` or ``{``; each JSON text the decoder reads starts a run.
In each run the escapes and string contents are removed and the bracket depth is counted. This never
counts less than the JSON parser reaches (it stops at the first byte that is not JSON; the run goes on),
and runs of binary data (floats, meshes) break at their frequent control bytes. (A string of 144 MiB
or more may hide its start; ``--max-message-bytes`` keeps live's messages far below.)
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import MAX_DEPTH

_CONTROL = np.zeros(256, bool)
_CONTROL[[*range(0x09), 0x0B, 0x0C, *range(0x0E, 0x20)]] = True
_OPEN = np.zeros(256, bool)
_OPEN[[0x5B, 0x7B]] = True
_STRING_START = re.compile(rb"\xdd[\s\S]{4}(?=[ \t\n\r]*[\[{])")
"""A binary string (``0xdd`` and its length) whose text opens an array or object."""
_ESCAPE = re.compile(rb"\\[\s\S]")
_STRING = re.compile(rb'"[^"]*"')
DECODE_HEADROOM_BYTES = 1 << 30
"""Address space the decoder may add to the process, at least (bytes); more for large messages."""
HEADROOM_PER_BYTE = 64
"""...and this many bytes per byte of the message (a real graph decodes to about 10 x its size)."""


def _max_depth(text: bytes) -> int:
    """Deepest bracket nesting of one run (escapes and string contents removed; unmatched closes count)."""
    stripped = _STRING.sub(b'""', _ESCAPE.sub(b"__", text))
    codes = np.frombuffer(stripped, np.uint8)
    steps = np.isin(codes, (0x5B, 0x7B)).astype(np.int32) - np.isin(codes, (0x5D, 0x7D)).astype(np.int32)
    return int(np.cumsum(steps).max(initial=0))


def _crowded_runs(data: bytes) -> Iterator[bytes]:
    """The runs of ``data`` (see the module docstring) that open more than ``MAX_DEPTH`` brackets."""
    codes = np.frombuffer(data, np.uint8)
    cuts = np.flatnonzero(_CONTROL[codes])  # control bytes: a run ends before each
    starts = np.array([m.end() for m in _STRING_START.finditer(data)], np.int64)  # a run starts at each
    opens = np.flatnonzero(_OPEN[codes])
    run = np.searchsorted(cuts, opens) + np.searchsorted(starts, opens, "right")  # the run of each open
    _, first, counts = np.unique(run, return_index=True, return_counts=True)
    for k in np.flatnonzero(counts > MAX_DEPTH):
        at = int(opens[first[k]])
        c, s = int(np.searchsorted(cuts, at)), int(np.searchsorted(starts, at, "right"))
        lo = max(int(cuts[c - 1]) + 1 if c else 0, int(starts[s - 1]) if s else 0)
        hi = min(int(cuts[c]) if c < len(cuts) else len(data), int(starts[s]) - 5 if s < len(starts) else len(data))
        yield data[lo:hi]


def json_depth(data: bytes) -> int:
    """At least the deepest nesting any JSON text in ``data`` (a Spark-DSG message or file) reaches."""
    opens = data.count(b"[") + data.count(b"{")
    if opens <= MAX_DEPTH:
        return opens
    return max((_max_depth(run) for run in _crowded_runs(data)), default=0)


def check_json_depth(data: bytes, path: str | Path | None = None) -> None:
    """Raise ``BeliefSceneError`` (naming ``path``) when JSON in ``data`` nests deeper than ``MAX_DEPTH``."""
    if json_depth(data) > MAX_DEPTH:
        raise BeliefSceneError(f"JSON metadata nested too deeply (more than {MAX_DEPTH} levels); not decoded", path)


@contextlib.contextmanager
def bounded_memory(message_bytes: int) -> Iterator[None]:
    """While decoding a message of ``message_bytes``: the process may map only ``DECODE_HEADROOM_BYTES``
    (or ``HEADROOM_PER_BYTE`` x the size) more, so a huge declared length fails as ``MemoryError``
    instead of filling the memory. Does nothing where ``RLIMIT_AS`` or ``/proc`` is missing."""
    try:
        import resource

        in_use = int(Path("/proc/self/statm").read_text().split()[0]) * resource.getpagesize()
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError, AttributeError):
        yield
        return
    limit = in_use + max(DECODE_HEADROOM_BYTES, HEADROOM_PER_BYTE * message_bytes)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    if soft != resource.RLIM_INFINITY and soft <= limit:
        yield
        return
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
