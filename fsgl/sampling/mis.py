"""`mis`: ⌈M/2⌉ BSDF and ⌊M/2⌋ environment samples combined with the balance heuristic
(Veach 1997); numpy twin of glsl/sampling/mis.glsl. The two terms are shared with
`reference` and the glossy pixels of `fs-mis` and `fs-product` (glsl/sampling/mis_terms.glsl).
"""

from __future__ import annotations

import numpy as np

from fsgl.sampling.random import STREAM_MIS_BRDF, STREAM_MIS_ENV
from fsgl.sampling.shading import PixelPass


def brdf_terms(p: PixelPass, u: np.ndarray, nb: int, ne: int) -> np.ndarray:
    """Sum over BSDF samples ``u`` of f·cos·Lenv·v / (nb·pb + ne·pe)."""
    w, weight, pb = p.bsdf.sample(u)
    ok = pb > 0
    w, weight, pb = w[ok], weight[ok], pb[ok]
    balance = p.visibility(w) * pb / (nb * pb + ne * p.environment.pdf(w))
    return (weight * p.lookup(w) * balance[:, None]).sum(axis=0)


def env_terms(p: PixelPass, u: np.ndarray, nb: int, ne: int) -> np.ndarray:
    """Sum over environment samples ``u`` of f·cos·Lenv·v / (nb·pb + ne·pe)."""
    w, pe = p.environment.sample(u)
    pb = p.bsdf.pdf(w)
    ok = (pb > 0) & (pe > 0)
    w, pb, pe = w[ok], pb[ok], pe[ok]
    return (p.bsdf.eval(w) * p.lookup(w) * (p.visibility(w) / (nb * pb + ne * pe))[:, None]).sum(axis=0)


def estimate(p: PixelPass) -> np.ndarray:
    nb, ne = (p.spp + 1) // 2, p.spp // 2
    return (brdf_terms(p, p.pairs(STREAM_MIS_BRDF, nb), nb, ne)
            + env_terms(p, p.pairs(STREAM_MIS_ENV, ne), nb, ne))
