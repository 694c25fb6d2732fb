"""`env`: environment importance sampling over the whole map, as pbrt-v4 and Mitsuba 3
do (numpy twin of glsl/sampling/env.glsl; tables: fsgl.envmap.SamplingTables)."""

from __future__ import annotations

import numpy as np

from fsgl.sampling.random import STREAM_ENV
from fsgl.sampling.shading import PixelPass


def estimate(p: PixelPass) -> np.ndarray:
    w, pe = p.environment.sample(p.pairs(STREAM_ENV, p.spp))
    ok = pe > 0
    w, pe = w[ok], pe[ok]
    terms = p.bsdf.eval(w) * p.lookup(w) * (p.visibility(w) / pe)[:, None]
    return terms.sum(axis=0) / p.spp
