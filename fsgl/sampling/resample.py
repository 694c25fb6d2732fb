"""`resample`, importance resampling (numpy twin of glsl/sampling/resample.glsl): M draws
with replacement, cell i with probability I_i / S.

Draw m takes u = rand01, x = u*S, and the first cell whose running sum (the float32 CDF,
accumulated row-major exactly like the total S) exceeds x -- the standard inverse-CDF
binary search. x is clamped just below S (u*S can round up to S), so the cell found
always has CDF[i] > CDF[i-1], i.e. I_i > 0: zero cells are never drawn. The weight is
b/(M I) = S/(N M I), which makes the estimate unbiased.

Random numbers: exactly M ``rand01`` per grid, drawn even when the grid is all zero (then
nothing is taken), so the stream advances by M whatever the data.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fsgl.sampling.grid import (Selection, SelectionBatch, batch_grid_ndim, check_spp, grid_cdf,
                                prepare_grids)
from fsgl.sampling.random import rand01_many, stream_states


def first_above(cdf: NDArray[np.float32], x: NDArray[np.float32]) -> NDArray[np.int64]:
    """Per row b, the first index i with cdf[b, i] > x[b, m] (N-1 if none); shape of x.

    A vectorised binary search over the batch; any correct search gives the same index,
    so this matches the GLSL loop exactly.
    """
    n = cdf.shape[1]
    rows = np.arange(cdf.shape[0])[:, None]
    lo = np.zeros(x.shape, np.int64)
    hi = np.full(x.shape, n - 1, np.int64)
    while np.any(lo < hi):
        mid = (lo + hi) // 2
        above = cdf[rows, mid] > x
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, np.minimum(mid + 1, hi))
    return lo


def resample_many(importances: ArrayLike, spp: int, rng: ArrayLike,
                  grid_ndim: int | None = None) -> SelectionBatch:
    """Resampling on a batch (grid axes as in ``fs_many``); ``rng``: one stream state per grid."""
    check_spp(spp)
    grids, shape = prepare_grids(importances, batch_grid_ndim(importances, grid_ndim))
    states = stream_states(rng, grids.shape[0])
    b, n = grids.shape
    cdf = grid_cdf(grids)
    totals = cdf[:, -1].copy()
    u, states = rand01_many(states, spp)
    below_total = np.nextafter(totals, np.float32(0))[:, None]
    x = np.minimum(u * totals[:, None], below_total)
    cells = first_above(cdf, x)
    live = totals > 0  # an all-zero grid draws but takes nothing
    cells = cells[live].reshape(-1)
    grid_of = np.repeat(np.arange(b)[live], spp)
    weights = totals[grid_of] / (np.float32(spp * n) * grids[grid_of, cells])
    offsets = np.concatenate([[0], np.cumsum(np.where(live, spp, 0))]).astype(np.int64)
    return SelectionBatch("resample", shape, spp, totals, offsets, cells,
                          weights.astype(np.float32), states)


def resample(importance: ArrayLike, spp: int, rng: int) -> Selection:
    """Resampling on one grid (any dimension) with stream state ``rng``."""
    return resample_many(np.asarray(importance)[None], spp, [rng], grid_ndim=np.ndim(importance))[0]


# The registry's form (fsgl/sampling/registry.py): (importances, spp, rng, grid_ndim) -> SelectionBatch.
select = resample_many
