"""Seconds per pass of a render (RenderHooks(pass_timer=...) of Renderer.render), for `tools/bench_speed.py`.

GPU work is timed with GL timer queries (GL_TIME_ELAPSED, what the driver measured between
the begin and the end of the pass, not the Python around it; a pass too long for the
query's 32 bits is timed on the wall clock, finished); the read-back of the image to the
host is timed on the wall clock, since that is what it costs the caller.
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager
from typing import Iterator

import moderngl

SATURATED_NS = 2**32 - 1  # the largest elapsed time moderngl's Query reports


class PassTimer:
    """Seconds per named pass, summed over every pass of every render it was given to."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.seconds: defaultdict[str, float] = defaultdict(float)

    @contextmanager
    def gpu(self, name: str) -> Iterator[None]:
        query = self.ctx.query(time=True)
        start = time.perf_counter()
        with query:
            yield
        self.ctx.finish()
        wall = time.perf_counter() - start
        # moderngl reads the query's result as 32 bits: a pass longer than 2^32 ns (4.3 s,
        # e.g. a software renderer at 512x384) saturates, and its finished wall time is
        # then the better measure (on such a renderer, the same thing).
        elapsed = query.elapsed
        self.seconds[name] += wall if elapsed >= SATURATED_NS else elapsed * 1e-9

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
