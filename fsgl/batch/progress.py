"""What a batch tells its user: a progress line (jobs done, rate, time left), each failure
and lost worker as it happens, and a summary at the end."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

LIVE_INTERVAL_S = 0.25   # redraws of the progress line on a terminal
PLAIN_INTERVAL_S = 10.0  # a progress line this often into a log file


@dataclass
class BatchSummary:
    """What run_batch did.

    Attributes:
        total: the spec's jobs.
        skipped: jobs done by an earlier run (outputs and checksums in the manifest).
        rendered: jobs rendered by this run.
        failed: the ids of the jobs that failed.
        seconds: this run's wall time.
        workers: the workers it ran on.
        devices: their GL renderers.
        manifest: DIR/manifest.jsonl.
        dataset_files: a data set spec's files (transforms.json, ...), once every frame is done.
    """

    total: int                    # the spec's jobs
    skipped: int                  # done by an earlier run: outputs and checksums in the manifest
    rendered: int = 0
    failed: list[str] = field(default_factory=list)  # ids
    seconds: float = 0.0
    workers: int = 0
    devices: tuple[str, ...] = ()
    manifest: Path | None = None
    dataset_files: tuple[Path, ...] = ()

    @property
    def left(self) -> int:
        """Jobs neither done nor failed (an interrupted run)."""
        return self.total - self.skipped - self.rendered - len(self.failed)

    @property
    def rate(self) -> float:
        """Renders per second of this run, start-up included."""
        return self.rendered / self.seconds if self.seconds > 0 else 0.0

    def describe(self) -> str:
        parts = [f"{self.rendered} rendered", f"{self.skipped} already done", f"{len(self.failed)} failed"]
        if self.left:
            parts.append(f"{self.left} left")
        text = f"batch: {self.total} jobs: {', '.join(parts)}"
        if self.rendered or self.failed:
            text += (f"; {self.seconds:.1f} s, {self.rate:.2f} renders/s on {self.workers} "
                     f"worker{'s' if self.workers != 1 else ''} ({', '.join(self.devices)})")
        text += f"; {self.manifest}" if self.manifest else ""
        if self.dataset_files:
            text += f"; data set: {len(self.dataset_files)} files ({', '.join(p.name for p in self.dataset_files[:3])} ...)"
        return text


class BatchReport:
    """Writes to ``stream`` (None: silent); ``live``: the progress line too."""

    def __init__(self, stream: TextIO | None, live: bool = True) -> None:
        self.stream, self.live = stream, live and stream is not None
        self.tty = bool(stream is not None and stream.isatty())
        self._open = False  # a progress line without its newline is on the terminal
        self._drawn = 0.0

    def progress(self, summary: BatchSummary, force: bool = False) -> None:
        now = time.monotonic()
        interval = LIVE_INTERVAL_S if self.tty else PLAIN_INTERVAL_S
        if not self.live or (not force and now - self._drawn < interval):
            return
        self._drawn = now
        done = summary.rendered + len(summary.failed)
        todo = summary.total - summary.skipped
        line = f"batch: {done}/{todo} jobs, {len(summary.failed)} failed"
        if summary.rate > 0:
            line += f", {summary.rate:.2f} renders/s"
            if summary.left:
                line += f", {_duration(summary.left / summary.rate)} left"
        self._write(("\r" + line + "\033[K") if self.tty else line + "\n")
        self._open = self.tty

    def notice(self, text: str) -> None:
        """One line: a failed job, a lost worker, a warning."""
        self._write(("\r\033[K" if self._open else "") + text + "\n")
        self._open = False

    def end(self) -> None:
        if self._open:
            self._write("\n")
            self._open = False

    def _write(self, text: str) -> None:
        if self.stream is not None:
            self.stream.write(text)
            self.stream.flush()


def _duration(seconds: float) -> str:
    minutes, secs = divmod(int(seconds + 0.5), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"
