"""Seconds per pass of a render (Renderer.render(..., pass_timer=...)), for `tools/bench_speed.py`.

GPU work is timed with GL timer queries (GL_TIME_ELAPSED, what the driver measured between
the begin and the end of the pass, not the Python around it); the read-back of the image
to the host is timed on the wall clock, since that is what it costs the caller.
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager
from typing import Iterator

import moderngl


class PassTimer:
    """Seconds per named pass, summed over every pass of every render it was given to."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.seconds: defaultdict[str, float] = defaultdict(float)

    @contextmanager
    def gpu(self, name: str) -> Iterator[None]:
        query = self.ctx.query(time=True)
        with query:
            yield
        self.seconds[name] += query.elapsed * 1e-9  # waits for the pass to finish

    @contextmanager
    def wall(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        yield
        self.seconds[name] += time.perf_counter() - start


class Untimed(PassTimer):
    """Times nothing: what a render without a timer uses, at no cost."""

    def __init__(self) -> None:
        self.seconds = defaultdict(float)

    @contextmanager
    def gpu(self, name: str) -> Iterator[None]:
        yield

    @contextmanager
    def wall(self, name: str) -> Iterator[None]:
        yield
