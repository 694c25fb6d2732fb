"""`brdf`: cosine-weighted hemisphere sampling (numpy twin of glsl/sampling/brdf.glsl).

With the cosine warp J·cos/π = 1, so every sample's weight is the albedo exactly.
"""

from __future__ import annotations

import numpy as np

from fsgl.hemisphere import hemisphere_directions
from fsgl.sampling.random import STREAM_BRDF
from fsgl.sampling.shading import PixelPass


def estimate(p: PixelPass) -> np.ndarray:
    w = hemisphere_directions(p.normal, p.pairs(STREAM_BRDF, p.spp))
    return p.albedo * (p.lookup(w) * p.visibility(w)[:, None]).mean(axis=0)
