"""Grid samplers: the numpy reference twin of glsl/sampling/ (see docs/sampling.md).

Every grid sampler maps an importance grid to a :class:`Selection` (cells + weights) whose
:func:`estimate` approximates the grid quadrature (1/N) sum F. Names are the ones the
CLI and the GLSL use. ``sample`` / ``sample_many`` dispatch by name; deterministic
samplers ignore ``rng``, random ones require it (one uint32 stream state per grid, e.g.
from :func:`seed_for`).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from fsgl.sampling.dither import dither, dither_many
from fsgl.sampling.fs import fs, fs_many, fs_serpentine, fs_serpentine_many
from fsgl.sampling.grid import Selection, SelectionBatch, cell_centres, estimate
from fsgl.sampling.random import (STREAM_BRDF, STREAM_DITHER, STREAM_RESAMPLE, pcg_hash, rand01,
                                  rand01_many, seed_for)
from fsgl.sampling.resample import resample, resample_many

GRID_SAMPLERS: tuple[str, ...] = ("fs", "fs-serpentine", "dither", "resample")
RANDOM_SAMPLERS: frozenset[str] = frozenset({"dither", "resample"})

_MANY: dict[str, Callable[..., SelectionBatch]] = {
    "fs": lambda grids, spp, rng, grid_ndim: fs_many(grids, spp, grid_ndim),
    "fs-serpentine": lambda grids, spp, rng, grid_ndim: fs_serpentine_many(grids, spp),
    "dither": dither_many,
    "resample": resample_many,
}


def sample_many(name: str, importances: ArrayLike, spp: int, rng: ArrayLike | None = None,
                grid_ndim: int | None = None) -> SelectionBatch:
    """Run grid sampler ``name`` on a batch (last ``grid_ndim`` axes, default all but the first)."""
    if name not in _MANY:
        raise ValueError(f"unknown grid sampler {name!r}; choose one of {', '.join(GRID_SAMPLERS)}")
    if name in RANDOM_SAMPLERS and rng is None:
        raise ValueError(f"sampler {name!r} is random: pass rng (one stream state per grid)")
    return _MANY[name](importances, spp, rng, grid_ndim)


def sample(name: str, importance: ArrayLike, spp: int, rng: int | None = None) -> Selection:
    """Run grid sampler ``name`` on one grid (all axes of ``importance``)."""
    grid = np.asarray(importance)
    return sample_many(name, grid[None], spp, None if rng is None else [rng], grid_ndim=grid.ndim)[0]


__all__ = [
    "GRID_SAMPLERS", "RANDOM_SAMPLERS", "STREAM_BRDF", "STREAM_DITHER", "STREAM_RESAMPLE",
    "Selection", "SelectionBatch", "cell_centres", "dither", "dither_many", "estimate", "fs",
    "fs_many", "fs_serpentine", "fs_serpentine_many", "pcg_hash", "rand01", "rand01_many",
    "resample", "resample_many", "sample", "sample_many", "seed_for",
]
