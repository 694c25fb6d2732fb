"""DIR/manifest.jsonl: one JSON line per finished or failed job, the batch's memory.

Only the batch's main process writes it, and only after a job's outputs are in place, one
whole line per write, so a line names only files that are there whole. The latest line of
a job counts: a rerun skips a job whose line says done and whose files still have the
checksums it records, and redoes every other.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path
from typing import Any

from fsgl.batch.jobs import Job, OutputOptions
from fsgl.errors import FsglError

MANIFEST_NAME = "manifest.jsonl"


def file_checksum(path: Path) -> str | None:
    """SHA-256 of the file (hex), None if it is missing."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except FileNotFoundError:
        return None


class Manifest:
    """The manifest of ``folder``, open for appending (``with Manifest(folder) as manifest``)."""

    def __init__(self, folder: Path) -> None:
        self.folder, self.path = folder, folder / MANIFEST_NAME
        self._fd: int | None = None

    def __enter__(self) -> "Manifest":
        self._repair()
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        except OSError as exc:
            raise FsglError(f"cannot write {self.path}: {exc.strerror}") from None
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def records(self) -> dict[str, dict[str, Any]]:
        """The latest record of each job id."""
        latest: dict[str, dict[str, Any]] = {}
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return latest
        except (OSError, UnicodeDecodeError) as exc:
            raise FsglError(f"cannot read {self.path}: {exc}") from None
        for number, line in enumerate(text.splitlines(), 1):
            try:
                record = json.loads(line)
                latest[str(record["id"])] = record
            except (ValueError, KeyError, TypeError):
                warnings.warn(f"{self.path}:{number}: not a manifest record; ignored")
        return latest

    def append(self, record: dict[str, Any]) -> None:
        assert self._fd is not None, "append inside `with`"
        line = (json.dumps(record, sort_keys=True) + "\n").encode("utf-8")
        try:
            written = os.write(self._fd, line)  # O_APPEND: one write, one whole line
        except OSError as exc:
            raise FsglError(f"cannot write {self.path}: {exc.strerror}") from None
        if written != len(line):
            self._cut(os.fstat(self._fd).st_size - written)
            raise FsglError(f"cannot write {self.path}: only {written} of {len(line)} bytes were written")

    def _repair(self) -> None:
        """Cut a last line without its newline: the batch was killed while appending it."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return
        except OSError as exc:
            raise FsglError(f"cannot read {self.path}: {exc.strerror}") from None
        if data and not data.endswith(b"\n"):
            warnings.warn(f"{self.path}: its last line was cut short (the batch was killed while "
                          f"writing it); removed")
            self._cut(data.rfind(b"\n") + 1)

    def _cut(self, size: int) -> None:
        try:
            os.truncate(self.path, size)
        except OSError as exc:
            raise FsglError(f"cannot repair {self.path}: {exc.strerror}") from None


def is_finished(record: dict[str, Any] | None, job: Job, outputs: OutputOptions, folder: Path) -> bool:
    """Whether ``record`` says ``job`` is done with the outputs asked for now, and its files
    are still there with the checksums it records."""
    if record is None or record.get("status") != "done":
        return False
    # A job's id hashes its settings, except a name given in the spec (a data set's frame):
    # such a job given other settings is not the one done.
    if job.name is not None and record.get("settings") != json.loads(json.dumps(job.settings())):
        return False
    checksums = record.get("outputs")
    names = job.file_names(outputs)
    if not isinstance(checksums, dict) or not all(name in checksums for name in names):
        return False
    if outputs.png and record.get("exposure") != outputs.exposure:
        return False
    return all(file_checksum(folder / name) == checksums[name] for name in names)
