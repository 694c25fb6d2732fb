"""`fs`: the paper's Floyd-Steinberg sampler as its text says, in any dimension
(numpy twin of glsl/sampling/fs.glsl): row-major scan, a sample where the accumulated
importance is greater than I_T. The scan and the choices the paper leaves open:
fsgl/sampling/diffusion.py.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fsgl.sampling.diffusion import diffusion_batch
from fsgl.sampling.grid import Selection, SelectionBatch


def fs_many(importances: ArrayLike, spp: int, grid_ndim: int | None = None) -> SelectionBatch:
    """``fs`` on a batch: the last ``grid_ndim`` axes (default: all but the first) are a grid."""
    return diffusion_batch("fs", importances, spp, grid_ndim, serpentine=False, level=1.0)


def fs(importance: ArrayLike, spp: int) -> Selection:
    """The paper's Floyd-Steinberg sampler on one grid of any dimension."""
    return fs_many(np.asarray(importance)[None], spp, grid_ndim=np.ndim(importance))[0]


def select(importances: ArrayLike, spp: int, rng: ArrayLike | None = None,
           grid_ndim: int | None = None) -> SelectionBatch:
    """The registry's form (fsgl/sampling/registry.py); deterministic, so ``rng`` is unused."""
    return fs_many(importances, spp, grid_ndim)
