"""The pixel estimator that every grid sampler shares (numpy twin of
glsl/sampling/grid_estimator.glsl; the paper's section 3).

Each pixel's R1 x R2 grid in the primary sample space of the cosine-weighted BRDF holds
I(u) = luminance(Lenv(w(u)) · albedo); the sampler's ``select`` chooses cells with
weights, and only those get a visibility test. With J·cos/π = 1, F(u) = albedo·Lenv·v and
Σ weight·F estimates the grid quadrature of the integral.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from fsgl.envmap import luminance
from fsgl.hemisphere import hemisphere_directions
from fsgl.sampling.grid import SelectionBatch, cell_centres
from fsgl.sampling.shading import PixelPass

GridSelect = Callable[[ArrayLike, int, ArrayLike | None, int | None], SelectionBatch]


def estimate(p: PixelPass, select: GridSelect, stream: int | None) -> np.ndarray:
    """``select``'s estimate for one pixel; ``stream``: its random stream (None: deterministic)."""
    u = cell_centres(p.grid) + np.asarray(p.grid_shift, np.float64) / np.asarray(p.grid, np.float64)
    w = hemisphere_directions(p.normal, u.reshape(-1, 2))
    radiance = p.lookup(w).astype(np.float64)
    importance = luminance((radiance * p.albedo).astype(np.float32)).reshape(p.grid)
    rng = None if stream is None else [int(p.stream(stream))]
    selection = select(importance[None], p.spp, rng, 2)[0]
    weights = selection.weights.astype(np.float64) * p.visibility(w[selection.cells])
    return p.albedo * (weights[:, None] * radiance[selection.cells]).sum(axis=0)
