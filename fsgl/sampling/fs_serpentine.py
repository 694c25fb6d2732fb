"""`fs-serpentine`: the authors' GPU variant of the Floyd-Steinberg sampler (numpy twin
of glsl/sampling/fs_serpentine.glsl): serpentine scan over a 2D grid with mirrored
weights, a sample where the accumulator exceeds I_T/2 (fsgl/sampling/diffusion.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fsgl.errors import FsglError
from fsgl.sampling.diffusion import diffusion_batch
from fsgl.sampling.grid import Selection, SelectionBatch


def fs_serpentine_many(importances: ArrayLike, spp: int) -> SelectionBatch:
    """``fs-serpentine`` on a batch of 2D grids of shape (B, R1, R2)."""
    return diffusion_batch("fs-serpentine", importances, spp, 2, serpentine=True, level=0.5)


def fs_serpentine(importance: ArrayLike, spp: int) -> Selection:
    """The serpentine variant on one 2D grid."""
    if np.ndim(importance) != 2:
        raise FsglError(f"the serpentine scan is defined for 2D grids, not {np.ndim(importance)}D")
    return fs_serpentine_many(np.asarray(importance)[None], spp)[0]


def select(importances: ArrayLike, spp: int, rng: ArrayLike | None = None,
           grid_ndim: int | None = None) -> SelectionBatch:
    """The registry's form (fsgl/sampling/registry.py); deterministic, 2D grids only."""
    if grid_ndim not in (None, 2):
        raise FsglError(f"the serpentine scan is defined for 2D grids, not {grid_ndim}D")
    return fs_serpentine_many(importances, spp)
