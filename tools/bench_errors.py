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
    errors, seconds = timed_errors_by_mask(render, seeds, reference, {"": mask})
    return errors[""], seconds


def timed_errors_by_mask(render: Callable[[int], np.ndarray], seeds: int, reference: np.ndarray,
                         masks: dict[str, np.ndarray]) -> tuple[dict[str, float], float]:
    """timed_errors over each of ``masks``, from the same renders."""
    render(seeds)
    errors: dict[str, list[float]] = {name: [] for name in masks}
    seconds = []
    for seed in range(seeds):
        start = time.perf_counter()
        image = render(seed)
        seconds.append(time.perf_counter() - start)
        for name, mask in masks.items():
            errors[name].append(relative_mse(image, reference, mask))
    return {name: float(np.mean(e)) for name, e in errors.items()}, statistics.median(seconds)
