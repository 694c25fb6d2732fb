"""Progress on stderr through tqdm: a bar with the rate and the time left on a terminal, one
final line elsewhere (a log file, a pipe, CI), nothing with ``--quiet``."""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import TextIO

from tqdm import tqdm


class Progress:
    """Steps of one piece of work (a render's passes, a comparison's renders).

    ``update(done, total)`` reports where the work is (the renderer's progress callback);
    ``advance(note)`` counts one more step and shows ``note`` above the bar. As a context
    manager it ends with the final line when the work succeeded and without it when the
    work raised (the error is the last line then)."""

    def __init__(self, label: str, unit: str, total: int | None = None, quiet: bool = False,
                 stream: TextIO | None = None) -> None:
        self.label, self.unit, self.total, self.done = label, unit, total, 0
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        self.quiet = quiet
        self._bar: tqdm | None = None
        if not quiet and self.stream.isatty():
            self._bar = tqdm(total=total, desc=label, unit=unit, file=self.stream, dynamic_ncols=True, leave=True)

    def update(self, done: int, total: int | None = None) -> None:
        self.done = done
        if total is not None:
            self.total = total
        if self._bar is not None:
            if total is not None and self._bar.total != total:
                self._bar.total = total
            self._bar.update(done - self._bar.n)

    def advance(self, note: str | None = None) -> None:
        if note is not None and self._bar is not None:
            self._bar.write(note, file=self.stream)
        self.update(self.done + 1)

    def finish(self) -> None:
        """The work is done: close the bar, or print the one final line."""
        if self._bar is not None:
            self.close()
        elif not self.quiet:
            seconds = time.perf_counter() - self.start
            count = self.done if self.total is None else f"{self.done}/{self.total}"
            unit = self.unit if (self.total or self.done) == 1 else self.unit + _plural(self.unit)
            print(f"{self.label}: {count} {unit} in {seconds:.2f} s", file=self.stream, flush=True)

    def close(self) -> None:
        """Stop drawing, without the final line (the work failed or was interrupted)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if kind is None:
            self.finish()
        else:
            self.close()


def _plural(unit: str) -> str:
    return "es" if unit.endswith("s") else "s"
