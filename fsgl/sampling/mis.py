"""`mis`: ⌈M/2⌉ BSDF and ⌊M/2⌋ environment samples combined with the balance heuristic
(Veach 1997), each kind's independent samples taken in a sorted order (sorted_points);
numpy twin of glsl/sampling/mis.glsl. The two terms are shared with
`reference` and the glossy pixels of `fs-mis` and `fs-product` (glsl/sampling/mis_terms.glsl).
"""

from __future__ import annotations

import numpy as np

from fsgl.sampling.random import STREAM_MIS_BRDF, STREAM_MIS_ENV, rand01_many
from fsgl.sampling.shading import PixelPass
from fsgl.shared_constants import BELOW_ONE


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


def sorted_points(p: PixelPass, stream: int, count: int, sorted_axis: int) -> np.ndarray:
    """(count, 2) independent uniform points of ``stream``, in the order of coordinate
    ``sorted_axis``: that coordinate by exponential spacings of the stream's first count + 1
    numbers (the order statistics of count uniforms), the other one the next count numbers.
    The same set of points in distribution as independent ones, so the estimate's statistics
    are those of independent samples; the order keeps neighbouring pixels' k-th shadow rays
    pointing alike, which llvmpipe traces together (glsl/sampling/mis_terms.glsl)."""
    draws = rand01_many(p.stream(stream), 2 * count + 1)[0]
    spacings = -np.log(1.0 - draws[:count + 1].astype(np.float64))
    reached = np.cumsum(spacings)
    points = np.empty((count, 2))
    points[:, sorted_axis] = np.minimum(reached[:count] / reached[-1], BELOW_ONE)
    points[:, 1 - sorted_axis] = draws[count + 1:]
    return points


def estimate(p: PixelPass) -> np.ndarray:
    """The BSDF's samples in the order of u.x, the environment's in that of u.y."""
    nb, ne = (p.spp + 1) // 2, p.spp // 2
    return (brdf_terms(p, sorted_points(p, STREAM_MIS_BRDF, nb, 0), nb, ne)
            + env_terms(p, sorted_points(p, STREAM_MIS_ENV, ne, 1), nb, ne))
