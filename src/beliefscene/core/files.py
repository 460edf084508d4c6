"""Atomic file output: every file is written to a temporary name beside it and renamed, so a
crash or Ctrl-C never leaves a half-written output (DESIGN: never lose work); inside
``staged_outputs`` the renames wait until every output of the run is written, so a failed run leaves
every existing output as it was. Outputs are checked before the work (``check_output_file``: name
length, folder, writable). Input is read with one clear error for any bad file, never hanging or
growing without bound: only regular files up to a stated size (``read_input_bytes``,
``check_input_file``), JSON (``read_json``) and YAML (``load_yaml``: safe loader, aliases expanded
at most to ``MAX_DATA_ITEMS`` items)."""

from __future__ import annotations

import codecs
import contextlib
import io
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.limits import MAX_DATA_ITEMS, MAX_INPUT_BYTES, NAME_MAX_BYTES, OUTPUT_NAME_MAX_BYTES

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


def _encoded_length(name: str, path: Path) -> int:
    try:
        return len(os.fsencode(name))
    except UnicodeEncodeError:
        raise BeliefSceneError("the name is not valid text (a lone surrogate); cannot write it", path) from None


def _check_name_lengths(path: Path) -> None:
    """Raise when a folder name of ``path`` is over ``NAME_MAX_BYTES`` or its own name over
    ``OUTPUT_NAME_MAX_BYTES`` (room for the temporary name it is written under)."""
    for part in path.parent.parts:
        if (size := _encoded_length(part, path)) > NAME_MAX_BYTES:
            raise BeliefSceneError(f"a folder name of {size} bytes, more than the limit of {NAME_MAX_BYTES}", path)
    if (size := _encoded_length(path.name, path)) > OUTPUT_NAME_MAX_BYTES:
        problem = (f"the name is {size} bytes long, more than the limit of {OUTPUT_NAME_MAX_BYTES} for an output "
                   f"({NAME_MAX_BYTES} less room for its temporary name)")  # fmt: skip
        raise BeliefSceneError(problem, path)


def _check_file_target(path: Path) -> Path:
    """The checks of ``check_output_file`` short of the probe; returns the nearest existing folder."""
    _check_name_lengths(path)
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
    _check_name_lengths(path)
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


@dataclass(frozen=True)
class _Staged:
    """A written output waiting for its rename: ``tmp`` (a file or a folder) becomes ``path``."""

    tmp: Path
    path: Path
    folder: bool

    def discard(self) -> None:
        if self.folder:
            shutil.rmtree(self.tmp, ignore_errors=True)
        else:
            self.tmp.unlink(missing_ok=True)


_STAGE: ContextVar[list[_Staged] | None] = ContextVar("beliefscene_staged_outputs", default=None)


def _put_in_place(item: _Staged) -> None:
    """Rename ``item.tmp`` to ``item.path`` (a folder: the old one moved aside, then deleted)."""
    if not item.folder:
        os.replace(item.tmp, item.path)
        return
    old = None
    if item.path.exists():
        old = Path(tempfile.mkdtemp(dir=item.path.parent, prefix=f".{item.path.name}.old-"))
        os.replace(item.path, old / item.path.name)
    os.replace(item.tmp, item.path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _place(item: _Staged, staged: bool) -> None:
    """Put ``item`` in place now, or, inside ``staged_outputs`` (and ``staged``), when the run succeeds."""
    stage = _STAGE.get()
    if stage is None or not staged:
        _put_in_place(item)
        return
    for earlier in [e for e in stage if e.path == item.path]:  # written twice: the last one counts
        earlier.discard()
        stage.remove(earlier)
    stage.append(item)


@contextlib.contextmanager
def staged_outputs() -> Iterator[None]:
    """All outputs of a run, or none: every atomic write inside the block (``atomic_write_*``,
    ``atomic_save*``, ``write_folder_atomically``) goes to its temporary name, and the renames into
    place happen only when the block ends without an exception; otherwise every temporary is deleted
    and every existing output stays as it was. (Writes made with ``staged=False``, e.g. caches, are put
    in place at once.) The renames at the end are the only window in which a crash leaves a mix."""
    stage: list[_Staged] = []
    token = _STAGE.set(stage)
    try:
        yield
    except BaseException:
        for item in stage:
            item.discard()
        raise
    finally:
        _STAGE.reset(token)
    for k, item in enumerate(stage):
        try:
            _put_in_place(item)
        except OSError as error:
            for rest in stage[k:]:
                rest.discard()
            raise BeliefSceneError(f"cannot write: {error.strerror or error}", item.path) from None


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
        _place(_Staged(fresh, path, folder=True), staged=True)
    except OSError as error:
        shutil.rmtree(fresh, ignore_errors=True)
        raise BeliefSceneError(f"cannot write: {error.strerror or error}", path) from None
    except BaseException:
        shutil.rmtree(fresh, ignore_errors=True)
        raise
    return result


def atomic_write_bytes(path: str | Path, data: bytes, staged: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically, with the usual permissions (mkstemp alone gives 0600);
    inside ``staged_outputs`` (unless not ``staged``) it is renamed into place when the run succeeds.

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
        _place(_Staged(Path(tmp), path, folder=False), staged)
    except OSError as error:
        Path(tmp).unlink(missing_ok=True)
        raise BeliefSceneError(f"cannot write: {error.strerror or error}", path) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str, staged: bool = True) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (``staged``: see ``atomic_write_bytes``)."""
    return atomic_write_bytes(path, text.encode("utf-8"), staged)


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


def _input_stat(path: Path, what: str, max_bytes: int | None) -> os.stat_result:
    """The ``stat`` of an input file; one BeliefSceneError unless it is a regular file of at most ``max_bytes``."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise BeliefSceneError("file not found", path) from None
    except OSError as error:
        raise BeliefSceneError(f"cannot read: {error.strerror or error}", path) from None
    if stat.S_ISDIR(info.st_mode):
        raise BeliefSceneError(f"is a folder, expected a {what} file", path)
    if not stat.S_ISREG(info.st_mode):
        raise BeliefSceneError(f"is a device, FIFO or socket, not a regular file; expected a {what} file", path)
    if max_bytes is not None and info.st_size > max_bytes:
        problem = f"larger than the limit of {max_bytes / 1e6:g} MB for a {what} file ({info.st_size} bytes)"
        raise BeliefSceneError(f"{problem}; not read", path)
    return info


def check_input_file(path: str | Path, what: str = "input", max_bytes: int | None = MAX_INPUT_BYTES) -> Path:
    """``path`` when it is a regular file of at most ``max_bytes`` (``MAX_INPUT_BYTES``); one BeliefSceneError
    otherwise (missing, a folder, a device, FIFO or socket, too large), before anything reads it."""
    path = Path(path)
    _input_stat(path, what, max_bytes)
    return path


def read_input_bytes(path: str | Path, what: str = "input", max_bytes: int | None = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``: ``check_input_file``, then a read that never
    blocks (a FIFO put in its place meanwhile) and stops past ``max_bytes`` (a file that grows meanwhile)."""
    path = Path(path)
    _input_stat(path, what, max_bytes)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as handle:
            if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                raise BeliefSceneError(f"is not a regular file; expected a {what} file", path)
            data = handle.read() if max_bytes is None else handle.read(max_bytes + 1)
    except OSError as error:
        raise BeliefSceneError(f"cannot read: {error.strerror or error}", path) from None
    if max_bytes is not None and len(data) > max_bytes:
        raise BeliefSceneError(f"larger than the limit of {max_bytes / 1e6:g} MB for a {what} file; not read", path)
    return data


def read_json(path: str | Path, what: str = "JSON", max_bytes: int | None = MAX_INPUT_BYTES) -> Any:
    """Parse a UTF-8 JSON file; every failure (missing, a folder, a device or FIFO, binary, UTF-16, too
    deep, above ``max_bytes``) is one BeliefSceneError naming the file. ``what`` names the expected file
    in messages."""
    path = Path(path)
    text = _decode(read_input_bytes(path, what, max_bytes), path, what)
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


def expanded_items(root: Any, children: Callable[[Any], list[Any]], limit: int = MAX_DATA_ITEMS) -> int:
    """How many items ``root`` (a tree of nodes; ``children(node)``: the nodes below it) holds with every
    shared child counted once per reference (a "billion laughs" of aliases expands to 10**9), stopping past
    ``limit``; a cycle (a list inside itself) counts as past it. Linear in the distinct nodes: each node's
    expanded size is computed once (iterative, so deep nesting needs no recursion)."""
    sizes: dict[int, int] = {}
    open_: set[int] = set()
    stack: list[tuple[Any, list[Any] | None]] = [(root, None)]  # (node, its children once they are pushed)
    while stack:
        node, kids = stack.pop()
        key = id(node)
        if kids is None:  # first visit
            if key in sizes:
                continue
            kids = children(node)
            if not kids:
                sizes[key] = 0
                continue
            if key in open_:
                return limit + 1
            open_.add(key)
            stack.append((node, kids))
            stack.extend((kid, None) for kid in kids if id(kid) not in sizes)
            continue
        open_.discard(key)
        sizes[key] = len(kids) + sum(sizes[id(kid)] for kid in kids)
        if sizes[key] > limit:
            return limit + 1
    return sizes[id(root)]


def _yaml_children(node: Any) -> list[Any]:
    value = node.value
    if isinstance(value, str):  # a scalar
        return []
    if value and isinstance(value[0], tuple):  # a mapping's (key, value) pairs
        return [part for pair in value for part in pair]
    return value  # a sequence of nodes


def load_yaml(text: str, path: str | Path, max_items: int = MAX_DATA_ITEMS) -> Any:
    """The plain data of a YAML text, by PyYAML's safe loader (tags that would build objects or run code
    are errors). Aliases are allowed (real maps share lists) but the document, each alias expanded where
    it is used, may hold at most ``max_items`` nodes: a "billion laughs" is refused before it is built."""
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if expanded_items(node, _yaml_children, max_items) > max_items:
            problem = f"its aliases expand to more than {max_items:,} values (the limit); a YAML bomb?"
            raise BeliefSceneError(problem.replace(",", " "), path)
        return loader.construct_document(node)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(error, "problem", None) or str(error)
        raise BeliefSceneError(f"not valid YAML: {one_line(str(problem))}", path, where) from None
    except RecursionError:
        raise BeliefSceneError("YAML nested too deeply", path) from None
    finally:
        loader.dispose()


def user_cache_path(name: str) -> Path:
    """``$XDG_CACHE_HOME/beliefscene/NAME`` (default ``~/.cache/beliefscene/NAME``): the one cache folder."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "beliefscene" / name
