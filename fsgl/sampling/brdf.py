"""`brdf`: BSDF sampling (numpy twin of glsl/sampling/brdf.glsl): on a diffuse surface the
cosine warp, J·cos/π = 1, so every sample's weight is the albedo exactly; on a glossy one
the lobe mixture of fsgl.materials.bsdf.
"""

from __future__ import annotations

import numpy as np

from fsgl.sampling.random import STREAM_BRDF
from fsgl.sampling.shading import PixelPass


def estimate(p: PixelPass) -> np.ndarray:
    w, weight, pdf = p.bsdf.sample(p.pairs(STREAM_BRDF, p.spp))
    ok = pdf > 0
    return (weight[ok] * p.lookup(w[ok]) * p.visibility(w[ok])[:, None]).sum(axis=0) / p.spp
