"""`env`: environment importance sampling over the whole map, as pbrt-v4 and Mitsuba 3
do (numpy twin of glsl/sampling/env.glsl; tables: fsgl.envmap.SamplingTables)."""

from __future__ import annotations

import math

import numpy as np

from fsgl.sampling.random import STREAM_ENV
from fsgl.sampling.shading import PixelPass


def estimate(p: PixelPass) -> np.ndarray:
    w, pe = p.environment.sample(p.pairs(STREAM_ENV, p.spp))
    cos = w @ p.normal
    ok = (cos > 0) & (pe > 0)
    terms = p.lookup(w[ok]) * (p.visibility(w[ok]) * cos[ok] / math.pi / pe[ok])[:, None]
    return p.albedo * terms.sum(axis=0) / p.spp
