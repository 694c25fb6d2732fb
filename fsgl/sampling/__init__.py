"""The samplers: their registry (registry.py) and their numpy twins, one module each.

fsgl/sampling/<module>.py mirrors glsl/sampling/<module>.glsl. Grid samplers map an
importance grid to a :class:`Selection` (cells + weights) whose :func:`estimate`
approximates the grid quadrature (1/N) Σ F (docs/sampling.md); ``sample`` /
``sample_many`` run one by name. Deterministic samplers ignore ``rng``; random ones
require it (one uint32 stream state per grid, e.g. from :func:`seed_for`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fsgl.errors import FsglError
from fsgl.sampling.dither import dither_many
from fsgl.sampling.fs import fs_many
from fsgl.sampling.fs_serpentine import fs_serpentine_many
from fsgl.sampling.grid import Selection, SelectionBatch, cell_centres, estimate
from fsgl.sampling.random import (STREAM_BRDF, STREAM_DITHER, STREAM_RESAMPLE, pcg_hash, rand01,
                                  rand01_many, seed_for)
from fsgl.sampling.registry import GRID_SAMPLERS, RANDOM_SAMPLERS, SAMPLERS, Sampler, get_sampler
from fsgl.sampling.resample import resample_many


def sample_many(name: str, importances: ArrayLike, spp: int, rng: ArrayLike | None = None,
                grid_ndim: int | None = None) -> SelectionBatch:
    """Run grid sampler ``name`` on a batch (last ``grid_ndim`` axes, default all but the first)."""
    if name not in GRID_SAMPLERS:
        raise FsglError(f"unknown grid sampler {name!r}; choose one of {', '.join(GRID_SAMPLERS)}")
    if name in RANDOM_SAMPLERS and rng is None:
        raise FsglError(f"sampler {name!r} is random: pass rng (one stream state per grid)")
    return SAMPLERS[name].twin.select(importances, spp, rng, grid_ndim)


def sample(name: str, importance: ArrayLike, spp: int, rng: int | None = None) -> Selection:
    """Run grid sampler ``name`` on one grid (all axes of ``importance``)."""
    grid = np.asarray(importance)
    return sample_many(name, grid[None], spp, None if rng is None else [rng], grid_ndim=grid.ndim)[0]


# The single-grid functions (fs, dither, ...) live in their modules, whose names they would hide here.
__all__ = [
    "GRID_SAMPLERS", "RANDOM_SAMPLERS", "SAMPLERS", "STREAM_BRDF", "STREAM_DITHER", "STREAM_RESAMPLE",
    "Sampler", "Selection", "SelectionBatch", "cell_centres", "dither_many", "estimate", "fs_many",
    "fs_serpentine_many", "get_sampler", "pcg_hash", "rand01", "rand01_many", "resample_many", "sample",
    "sample_many", "seed_for",
]
