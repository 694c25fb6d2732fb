"""`dither`, random dithering, the paper's baseline (numpy twin of glsl/sampling/dither.glsl):
each cell independently, p = min(1, I/I_T).

A cell is taken when u < p for its own uniform u; the weight 1/(N p) makes the estimate
unbiased for the grid quadrature, and the expected count is sum(p) <= M (= M exactly
when no cell has p clipped at 1). As in the diffusion samplers the test avoids the
division I/I_T: with S = sum(I), u < M*I/S is evaluated as ``u*S < M*I`` (both products
correctly rounded in GLSL too), and p = 1 is decided by ``M*I >= S`` first, so a cell at
or above the threshold is taken whatever u*S rounds to. Cells with I = 0 are never taken.

Random numbers: one ``rand01`` per cell in row-major order, drawn for every cell (zero
or not, even for an all-zero grid), so the stream advances by exactly N per grid.
The 24-bit resolution of u makes p effectively a multiple of 2^-24 (bias below 2^-24 in
each cell's probability).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fsgl.sampling.grid import (Selection, SelectionBatch, batch_grid_ndim, check_spp, grid_totals,
                                prepare_grids, ragged)
from fsgl.sampling.random import rand01_many, stream_states


def dither_many(importances: ArrayLike, spp: int, rng: ArrayLike,
                grid_ndim: int | None = None) -> SelectionBatch:
    """Dithering on a batch (grid axes as in ``fs_many``); ``rng``: one stream state per grid."""
    check_spp(spp)
    grids, shape = prepare_grids(importances, batch_grid_ndim(importances, grid_ndim))
    states = stream_states(rng, grids.shape[0])
    n = grids.shape[1]
    totals = grid_totals(grids)[:, None]
    u, states = rand01_many(states, n)
    scaled = np.float32(spp) * grids  # M*I
    certain = scaled >= totals  # p = 1
    chosen = (grids > 0) & (certain | (u * totals < scaled))
    grid_of, cells, offsets = ragged(chosen)
    picked = grids[grid_of, cells]
    weights = np.where(certain[grid_of, cells], np.float32(1) / np.float32(n),
                       totals[grid_of, 0] / (np.float32(spp * n) * picked))
    return SelectionBatch("dither", shape, spp, totals[:, 0], offsets, cells,
                          weights.astype(np.float32), states)


def dither(importance: ArrayLike, spp: int, rng: int) -> Selection:
    """Dithering on one grid (any dimension) with stream state ``rng``."""
    return dither_many(np.asarray(importance)[None], spp, [rng], grid_ndim=np.ndim(importance))[0]


# The registry's form (fsgl/sampling/registry.py): (importances, spp, rng, grid_ndim) -> SelectionBatch.
select = dither_many
