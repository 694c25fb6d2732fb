"""`mis`: ⌈M/2⌉ cosine and ⌊M/2⌋ environment samples combined with the balance heuristic
(Veach 1997); numpy twin of glsl/sampling/mis.glsl. The two terms are shared with
`reference` (glsl/sampling/mis_terms.glsl)."""

from __future__ import annotations

import numpy as np

from fsgl.hemisphere import hemisphere_directions
from fsgl.sampling.random import STREAM_MIS_BRDF, STREAM_MIS_ENV
from fsgl.sampling.shading import PixelPass


def brdf_terms(p: PixelPass, u: np.ndarray, nb: int, ne: int) -> np.ndarray:
    """Sum over cosine samples ``u`` of f / (nb·pb + ne·pe), without the albedo."""
    w = hemisphere_directions(p.normal, u)
    pb = np.maximum(0.0, w @ p.normal) / np.pi
    ok = pb > 0
    w, pb = w[ok], pb[ok]
    return (p.lookup(w) * (p.visibility(w) * pb / (nb * pb + ne * p.environment.pdf(w)))[:, None]).sum(axis=0)


def env_terms(p: PixelPass, u: np.ndarray, nb: int, ne: int) -> np.ndarray:
    """Sum over environment samples ``u`` of f / (nb·pb + ne·pe), without the albedo."""
    w, pe = p.environment.sample(u)
    pb = np.maximum(0.0, w @ p.normal) / np.pi
    ok = (pb > 0) & (pe > 0)
    w, pb, pe = w[ok], pb[ok], pe[ok]
    return (p.lookup(w) * (p.visibility(w) * pb / (nb * pb + ne * pe))[:, None]).sum(axis=0)


def estimate(p: PixelPass) -> np.ndarray:
    nb, ne = (p.spp + 1) // 2, p.spp // 2
    return p.albedo * (brdf_terms(p, p.pairs(STREAM_MIS_BRDF, nb), nb, ne)
                       + env_terms(p, p.pairs(STREAM_MIS_ENV, ne), nb, ne))
