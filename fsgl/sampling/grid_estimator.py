"""The pixel estimator that every grid sampler shares (numpy twin of
glsl/sampling/grid_estimator.glsl; the paper's section 3).

Each pixel's R1 x R2 grid in the primary sample space of BSDF sampling (the cosine warp
on a diffuse surface) holds I(u) = luminance(Lenv(w(u)) · a(u)), a = f·cos/pdf the
sample's weight (the albedo where diffuse); the sampler's ``select`` chooses cells with
weights, and only those get a visibility test. F(u) = a·Lenv·v integrates over the primary
square to the pixel's radiance, and Σ weight·F estimates the grid quadrature of it.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from fsgl.envmap import luminance
from fsgl.sampling.grid import SelectionBatch, cell_centres
from fsgl.sampling.shading import PixelPass

GridSelect = Callable[[ArrayLike, int, ArrayLike | None, int | None], SelectionBatch]


def estimate(p: PixelPass, select: GridSelect, stream: int | None) -> np.ndarray:
    """``select``'s estimate for one pixel; ``stream``: its random stream (None: deterministic)."""
    u = cell_centres(p.grid) + np.asarray(p.grid_shift, np.float64) / np.asarray(p.grid, np.float64)
    w, a, pdf = p.bsdf.sample(u.reshape(-1, 2))
    a = np.where((pdf > 0)[:, None], a, 0.0)
    radiance = p.lookup(w).astype(np.float64)
    importance = luminance((radiance * a).astype(np.float32)).reshape(p.grid)
    rng = None if stream is None else [int(p.stream(stream))]
    selection = select(importance[None], p.spp, rng, 2)[0]
    weights = selection.weights.astype(np.float64) * p.visibility(w[selection.cells])
    return (weights[:, None] * a[selection.cells] * radiance[selection.cells]).sum(axis=0)
