"""Atomic file output: every file fsgl writes is there whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable, Collection

from fsgl.errors import FsglError


def check_writable_folder(path: Path) -> Path:
    """The folder ``path`` will be written in; a one-line FsglError if that cannot work."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FsglError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise FsglError(f"cannot write {path}: no permission to write in {folder}")
    return folder


def create_folder(path: Path) -> Path:
    """Create the output folder ``path`` (and its parents) or fail with a one-line FsglError."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FsglError(f"cannot create output folder {path}: {exc.strerror or exc}") from None
    return path


def temporary_prefix(path: Path) -> str:
    """The name with which write_atomically's temporary files for ``path`` begin."""
    return f".{path.name}."


def remove_temporaries(folder: Path, names: Collection[str]) -> int:
    """Remove the temporary files that writes of ``folder/name``, for each of ``names``,
    left behind when they were killed (SIGKILL runs no clean-up); the number removed.
    Only while nothing is writing them. The folder is listed once, however many names."""
    wanted, removed = set(names), 0
    with os.scandir(folder) as entries:
        for entry in entries:
            # mkstemp's names: prefix + random letters (no dots) + the suffix, if any.
            stem = entry.name[1:]
            if entry.name.startswith(".") and {stem.rsplit(".", 2)[0], stem.rsplit(".", 1)[0]} & wanted:
                Path(entry.path).unlink(missing_ok=True)
                removed += 1
    return removed


def write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` into a temporary file beside ``path``, then rename it onto ``path``.

    An interrupted or failing write (Ctrl-C, kill, a full disk) leaves no partial file.
    """
    folder = check_writable_folder(path)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=temporary_prefix(path), suffix=path.suffix, dir=folder)
    except OSError as exc:
        raise FsglError(f"cannot write {path}: {exc.strerror}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes files private; outputs are not
        os.replace(tmp, path)
    except OSError as exc:
        raise FsglError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        tmp.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
