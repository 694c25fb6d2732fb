"""Compute kernels timed in turns: the shared timing loop of tools/bench_texel_fetch.py and
tools/bench_local_arrays.py (imported from tools/, the scripts' own folder)."""

from __future__ import annotations

import statistics
import time
from typing import Callable, Mapping, NamedTuple

import moderngl


class Dispatch(NamedTuple):
    bind: Callable[[], None]  # what the kernel reads and writes, bound before each (untimed) run
    kernel: moderngl.ComputeShader
    groups: int


def median_dispatch_seconds(ctx: moderngl.Context, dispatches: Mapping[str, Dispatch], repeats: int) -> dict[str, float]:
    """Median wall seconds of each dispatch over ``repeats`` timed runs. The dispatches take
    turns, run by run, so that a shared machine's drifting load weighs on all alike; a first
    round is not timed (llvmpipe compiles a kernel on its first dispatch)."""
    times: dict[str, list[float]] = {name: [] for name in dispatches}
    for repeat in range(repeats + 1):
        for name, dispatch in dispatches.items():
            dispatch.bind()
            start = time.perf_counter()
            dispatch.kernel.run(dispatch.groups)
            ctx.finish()
            if repeat:
                times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}
