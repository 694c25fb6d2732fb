"""`reference`: converged ground truth (numpy twin of glsl/sampling/reference.glsl).

One BSDF and one environment sample per pair, balance heuristic, on Roberts' R2
low-discrepancy sequence in 0.32 fixed point (exact for any index) with a per-pixel
Cranley–Patterson shift that is the same in every pass, so that pass k continues the
sequence where pass k−1 ended.
"""

from __future__ import annotations

import numpy as np

from fsgl.sampling.mis import brdf_terms, env_terms
from fsgl.sampling.random import STREAM_REFERENCE, pcg_next, seed_for
from fsgl.sampling.shading import PixelPass
from fsgl.shared_constants import INV_2_24, R2_STEP_X, R2_STEP_Y

R2_STEP = np.array([R2_STEP_X, R2_STEP_Y], dtype=np.uint64)  # R2 in 0.32 fixed point


def r2_points(k: np.ndarray, shift: list[int]) -> np.ndarray:
    """Points ``k`` of the shifted R2 sequence as float32 (the top 24 bits)."""
    x = (np.asarray(shift, np.uint64)[None, :] + k[:, None] * R2_STEP[None, :]) & np.uint64(0xFFFFFFFF)
    return ((x >> np.uint64(8)).astype(np.float32) * np.float32(INV_2_24)).astype(np.float32)


def estimate(p: PixelPass) -> np.ndarray:
    state = seed_for(np.array(p.point.pixel), p.seed & 0xFFFFFFFF, STREAM_REFERENCE)  # not per pass
    shifts = []
    for _ in range(4):
        word, state = pcg_next(state)
        shifts.append(int(word))
    pairs = max(1, p.spp // 2)
    k = np.arange(p.pass_index * pairs, (p.pass_index + 1) * pairs, dtype=np.uint64)
    return (brdf_terms(p, r2_points(k, shifts[0:2]), pairs, pairs)
            + env_terms(p, r2_points(k, shifts[2:4]), pairs, pairs))
