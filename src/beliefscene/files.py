"""Atomic file output: every file is written to a temporary name beside it and renamed, so a
crash or Ctrl-C never leaves a half-written output (DESIGN: never lose work)."""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from beliefscene.errors import BeliefSceneError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_file(path: str | Path) -> Path:
    """Raise one clear error, before any work, when ``path`` cannot become a file: it is a folder, a
    folder above it is a file, or its nearest existing folder is not writable."""
    path = Path(path)
    if path.is_dir():
        raise BeliefSceneError("is a folder; expected a file name to write", path)
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise BeliefSceneError(f"cannot write here: {folder} is a file, not a folder", path)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise BeliefSceneError(f"cannot write here: folder {folder} is not writable", path)
    return path


def check_output_folder(path: str | Path) -> Path:
    """Like ``check_output_file`` for an output folder: it may exist as a folder, never as a file."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise BeliefSceneError("is a file; expected a folder to write", path)
    folder = path
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise BeliefSceneError(f"cannot write here: {folder} is a file, not a folder", path)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise BeliefSceneError(f"cannot write here: folder {folder} is not writable", path)
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, with the usual permissions (mkstemp alone gives 0600).

    A path that cannot be written (a folder, below a file, read-only, disk full) is one BeliefSceneError."""
    path = Path(path)
    check_output_file(path)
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
