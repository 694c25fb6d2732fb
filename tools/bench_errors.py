"""The measurement that tools/sampler_table.py and tools/compare_mitsuba.py share."""

from __future__ import annotations

import statistics
import time
from typing import Callable

import numpy as np

from fsgl.metrics import relative_mse


def timed_errors(render: Callable[[int], np.ndarray], seeds: int, reference: np.ndarray,
                 mask: np.ndarray) -> tuple[float, float]:
    """(mean relative MSE, median seconds) of ``render(seed)`` for seeds 0 … seeds − 1
    against ``reference`` over ``mask``, after an untimed render (shader compilation,
    Mitsuba's JIT and thread pool)."""
    render(seeds)
    errors, seconds = [], []
    for seed in range(seeds):
        start = time.perf_counter()
        image = render(seed)
        seconds.append(time.perf_counter() - start)
        errors.append(relative_mse(image, reference, mask))
    return float(np.mean(errors)), statistics.median(seconds)
