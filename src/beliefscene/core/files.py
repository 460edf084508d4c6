"""Atomic file output: every file is written to a temporary name beside it and renamed, so a
crash or Ctrl-C never leaves a half-written output (DESIGN: never lose work). Outputs are checked
before the work (``check_output_file``); JSON input is read with one clear error for any bad file
(``read_json``)."""

from __future__ import annotations

import codecs
import io
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

from beliefscene.core.errors import BeliefSceneError

T = TypeVar("T")

MAX_DEPTH = 64
"""Deepest nesting of JSON arrays and objects accepted in input files (scene JSON itself needs 6)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _nearest_folder(folder: Path, path: Path) -> Path:
    """The nearest existing folder at or above ``folder``; raise unless it is a writable folder."""
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise BeliefSceneError(f"cannot write here: {folder} is a file, not a folder", path)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise BeliefSceneError(f"cannot write here: folder {folder} is not writable", path)
    return folder


def _probe(folder: Path, path: Path) -> None:
    """Create and remove a file in ``folder``: the only test that holds for root, read-only mounts and
    pseudo file systems (``/proc``), where ``os.access`` says yes."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".beliefscene-probe-")
    except OSError as error:
        raise BeliefSceneError(f"cannot write here: folder {folder}: {error.strerror or error}", path) from None
    os.close(fd)
    os.unlink(probe)


def _refuse_special(path: Path) -> None:
    """Raise when ``path`` exists (through symlinks) and is neither a regular file nor a folder: a
    device (``/dev/full``), a FIFO or a socket is never replaced by an output."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        raise BeliefSceneError("is a device, FIFO or socket, not a regular file; refusing to write it", path)


def _check_file_target(path: Path) -> Path:
    """The checks of ``check_output_file`` short of the probe; returns the nearest existing folder."""
    _refuse_special(path)
    if path.is_dir():
        raise BeliefSceneError("is a folder; expected a file name to write", path)
    return _nearest_folder(path.parent, path)


def check_output_file(path: str | Path) -> Path:
    """Raise one clear error, before any work, when ``path`` cannot become a file: it is a folder, a
    device, FIFO or socket, a folder above it is a file, or its nearest existing folder is not writable
    (tried by creating a file there)."""
    path = Path(path)
    _probe(_check_file_target(path), path)
    return path


def check_output_folder(path: str | Path) -> Path:
    """Like ``check_output_file`` for an output folder: it may exist as a folder, never as a file."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise BeliefSceneError("is a file; expected a folder to write", path)
    _probe(_nearest_folder(path, path), path)
    return path


def check_replaceable_folder(path: str | Path, owned: Iterable[str]) -> Path:
    """``check_output_folder`` for a folder that ``write_folder_atomically`` replaces as a whole: an
    existing one may hold only the ``owned`` file names (an earlier output of the same kind), so
    that replacing it never deletes anything else."""
    path = check_output_folder(path)
    if path.is_dir():
        others = sorted(entry.name for entry in path.iterdir() if entry.name not in set(owned))
        if others:
            listed = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
            raise BeliefSceneError(f"holds other files ({listed}); write to a new or empty folder", path)
    return path


def write_folder_atomically(path: str | Path, write: Callable[[Path], T]) -> T:
    """Run ``write(folder)`` on a new hidden folder beside ``path``, then put it in ``path``'s place:
    a crash or Ctrl-C leaves ``path`` as it was (old or absent), never a mix of old and new files.
    An existing ``path`` is moved aside and deleted after the swap (the two renames are the only
    window; the old folder stays beside it as ``.NAME.old-*`` if a crash hits it)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fresh = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    except OSError as error:
        raise BeliefSceneError(f"cannot write: {error.strerror or error}", path) from None
    try:
        result = write(fresh)
        os.chmod(fresh, 0o777 & ~_umask())
        old = None
        if path.exists():
            old = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.old-"))
            os.replace(path, old / path.name)
        os.replace(fresh, path)
    except OSError as error:
        shutil.rmtree(fresh, ignore_errors=True)
        raise BeliefSceneError(f"cannot write: {error.strerror or error}", path) from None
    except BaseException:
        shutil.rmtree(fresh, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return result


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, with the usual permissions (mkstemp alone gives 0600).

    A path that cannot be written (a folder, a device or FIFO, below a file, read-only, disk full) is one
    BeliefSceneError."""
    path = Path(path)
    _check_file_target(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as error:
        raise BeliefSceneError(f"cannot write: {error.strerror or error}", path) from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as error:
        Path(tmp).unlink(missing_ok=True)
        raise BeliefSceneError(f"cannot write: {error.strerror or error}", path) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, data: Any, indent: int | None = 1) -> Path:
    """Write ``data`` as strict JSON (never a bare NaN or Infinity) atomically, with a final newline."""
    try:
        text = json.dumps(data, indent=indent, allow_nan=False)
    except ValueError:
        raise BeliefSceneError("cannot write: the data holds NaN or infinite numbers (not JSON)", path) from None
    return atomic_write_text(path, text + "\n")


def atomic_save_figure(fig: Any, path: str | Path, dpi: int = 110, **savefig: Any) -> Path:
    """Save a matplotlib figure as PNG atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, **savefig)
    return atomic_write_bytes(path, buffer.getvalue())


def atomic_torch_save(obj: Any, path: str | Path) -> Path:
    """``torch.save`` atomically."""
    import torch

    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return atomic_write_bytes(path, buffer.getvalue())


def atomic_savez(path: str | Path, **arrays: Any) -> Path:
    """``numpy.savez_compressed`` atomically."""
    import numpy as np

    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return atomic_write_bytes(path, buffer.getvalue())


def one_line(text: str, limit: int = 200) -> str:
    """One line of at most ``limit`` characters (schema messages quote the bad value whole)."""
    line = " ".join(text.split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _depth(data: Any) -> int:
    """Nesting depth of JSON arrays and objects (without recursion; stops counting past ``MAX_DEPTH``)."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, (dict, list)):
            deepest = max(deepest, level)
            if level > MAX_DEPTH:
                return level
            stack.extend((value, level + 1) for value in (item.values() if isinstance(item, dict) else item))
    return deepest


def _looks_utf16(head: bytes) -> bool:
    """ASCII text in UTF-16 without a BOM: every other byte is 0, the others are not."""
    even, odd = head[0::2], head[1::2]
    return len(head) >= 8 and ((even.count(0) > len(even) // 2 and odd.count(0) == 0) or
                               (odd.count(0) > len(odd) // 2 and even.count(0) == 0))  # fmt: skip


def _decode(raw: bytes, path: Path, what: str) -> str:
    """UTF-8 text of a JSON file (a UTF-8 BOM is allowed); one clear error for UTF-16/32 and binary files."""
    boms = (codecs.BOM_UTF32_LE, codecs.BOM_UTF32_BE, codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)
    if raw.startswith(boms):
        raise BeliefSceneError(f"UTF-16 or UTF-32 text; {what} must be UTF-8", path)
    head = raw[:4096]
    if b"\x00" in head:
        problem = (
            "UTF-16 text without a byte order mark" if _looks_utf16(head) else "a binary file (it holds NUL bytes)"
        )
        raise BeliefSceneError(f"{problem}; {what} must be UTF-8 text", path)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        problem = f"not UTF-8 text (byte 0x{raw[error.start]:02x} at offset {error.start}); a binary file?"
        raise BeliefSceneError(problem, path) from None


def _read_bytes(path: Path, max_bytes: int | None) -> bytes:
    """The file's bytes; a file above ``max_bytes`` is refused before it is read."""
    if max_bytes is not None and path.is_file() and path.stat().st_size > max_bytes:
        raise BeliefSceneError(f"larger than {max_bytes / 1e6:g} MB; not read", path)
    return path.read_bytes()


def read_json(path: str | Path, what: str = "JSON", max_bytes: int | None = None) -> Any:
    """Parse a UTF-8 JSON file; every failure (missing, a folder, binary, UTF-16, too deep, above
    ``max_bytes``) is one BeliefSceneError naming the file. ``what`` names the expected file in
    messages."""
    path = Path(path)
    try:
        raw = _read_bytes(path, max_bytes)
    except FileNotFoundError:
        raise BeliefSceneError("file not found", path) from None
    except IsADirectoryError:
        raise BeliefSceneError(f"is a folder, expected a {what} file", path) from None
    except OSError as error:
        raise BeliefSceneError(f"cannot read: {error.strerror or error}", path) from None
    text = _decode(raw, path, what)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise BeliefSceneError(f"not valid JSON: {error.msg}", path, f"line {error.lineno}") from None
    except RecursionError:
        raise BeliefSceneError(f"JSON nested too deeply (more than {MAX_DEPTH} levels)", path) from None
    except ValueError as error:  # e.g. an integer of more than 4300 digits
        raise BeliefSceneError(f"not valid JSON: {one_line(str(error))}", path) from None
    if _depth(data) > MAX_DEPTH:
        raise BeliefSceneError(f"JSON nested too deeply (more than {MAX_DEPTH} levels)", path)
    return data


def user_cache_path(name: str) -> Path:
    """``$XDG_CACHE_HOME/beliefscene/NAME`` (default ``~/.cache/beliefscene/NAME``): the one cache folder."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "beliefscene" / name
