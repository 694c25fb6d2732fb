"""`fs-mis`: Floyd–Steinberg error diffusion made unbiased and combined with environment
sampling (numpy twin of glsl/sampling/fs_mis.glsl).

Of M samples, N_g = M − k come from the pixel's importance grid and k = max(1, ⌊M/2⌋)
from the environment (fsgl/sampling/env.py); the two are combined with the balance
heuristic over their densities, as `mis` combines `brdf` and `env`.

- The grid part is one-dimensional error diffusion along the serpentine scan of the
  paper's R1 × R2 grid (I = luminance(Lenv · albedo) at the cell centres) with a random
  initial error U ∈ [0, 1) per pixel and pass: sample m goes to the first cell, in scan
  order, whose running sum C exceeds (m + U)·S/N_g (S = ΣI). This is systematic sampling:
  each cell's expected count is exactly N_g·I/S, whatever U's pattern, so the estimate
  is unbiased, and the samples stay as stratified along the scan as the diffusion's.
  Each sample is jittered uniformly inside its cell (two rand01), so the grid density in
  solid angle is p_g(ω) = N·I_cell(ω)·cos θ / (π S) — known for any direction, which is
  what the balance heuristic needs. Decisions use (m + U)·S < C·N_g (no division), in
  float32 in the same order as the GLSL, so both pick the same cells.
- The environment part is `env`'s piecewise-bilinear sampling (fsgl.envmap.SamplingTables).
  It covers what the grid misses: a sun between cell centres, where I is 0 or small.
- Each sample contributes Lenv·v·(cos θ/π) / (N_g p_g + k p_e); times the albedo.
  Unbiased wherever N_g p_g + k p_e > 0, i.e. wherever the map has radiance (p_e > 0
  there), up to float32 rounding of the running sums.

Random numbers: stream STREAM_FS_MIS_GRID gives U, then ξ1, ξ2 per grid sample in the
order of m; STREAM_FS_MIS_ENV gives the environment samples' (rand01, rand01) pairs.
"""

from __future__ import annotations

import math

import numpy as np

from fsgl.envmap import luminance
from fsgl.hemisphere import hemisphere_directions, orthonormal_frame
from fsgl.sampling.grid import cell_centres
from fsgl.sampling.random import STREAM_FS_MIS_ENV, STREAM_FS_MIS_GRID, rand01_many
from fsgl.sampling.shading import PixelPass


def environment_samples(spp: int) -> int:
    """k, the environment samples among M; the rest, M − k, come from the grid."""
    return max(1, spp // 2)


def serpentine_order(grid: tuple[int, int]) -> np.ndarray:
    """Flat cell indices in the scan order: row i1 forward when even, backward when odd."""
    r1, r2 = grid
    cells = np.arange(r1 * r2).reshape(r1, r2)
    cells[1::2] = cells[1::2, ::-1]
    return cells.reshape(-1)


def systematic_cells(importance: np.ndarray, order: np.ndarray, running: np.ndarray, count: int,
                     start: np.float32) -> np.ndarray:
    """The cells of ``count`` systematic samples along ``order`` with random start ``start``;
    ``running`` is the float32 running sum of ``importance`` in that order (its last, S)."""
    total = running[-1]
    if count == 0 or not total > 0:
        return np.zeros(0, np.int64)
    thresholds = ((np.arange(count, dtype=np.float32) + np.float32(start)) * total).astype(np.float32)
    reached = (running * np.float32(count)).astype(np.float32)
    steps = np.searchsorted(reached, thresholds, side="right")  # first step with C·N_g > (m + U)·S
    last = int(np.flatnonzero(importance[order] > 0)[-1])
    return order[np.minimum(steps, last)]  # a threshold rounded past the end: the last cell


def cell_of(p: PixelPass, w: np.ndarray) -> np.ndarray:
    """The grid cell (flat, row-major) whose primary-sample cell holds direction ``w``."""
    t, b = orthonormal_frame(p.normal)
    z = w @ p.normal
    u1 = np.clip(1.0 - z * z, 0.0, 1.0)
    u2 = np.mod(np.arctan2(w @ b, w @ t) / (2 * math.pi), 1.0)
    r1, r2 = p.grid
    return np.minimum((u1 * r1).astype(np.int64), r1 - 1) * r2 + np.minimum((u2 * r2).astype(np.int64), r2 - 1)


def estimate(p: PixelPass) -> np.ndarray:
    r1, r2 = p.grid
    n = r1 * r2
    k = environment_samples(p.spp)
    n_grid = p.spp - k
    centres = hemisphere_directions(p.normal, cell_centres(p.grid).reshape(-1, 2))
    blurred = p.environment.blurred_radiance(centres).astype(np.float64)
    importance = luminance((blurred * p.albedo).astype(np.float32)).astype(np.float32)
    order = serpentine_order(p.grid)
    running = np.add.accumulate(importance[order], dtype=np.float32)  # C along the scan
    total = running[-1]  # S, summed in scan order as the GLSL does
    draws = rand01_many(p.stream(STREAM_FS_MIS_GRID), 1 + 2 * n_grid)[0]
    cells = systematic_cells(importance, order, running, n_grid, draws[0])
    jitter = draws[1:1 + 2 * len(cells)].reshape(-1, 2).astype(np.float64)
    u = np.stack([(cells // r2 + jitter[:, 0]) / r1, (cells % r2 + jitter[:, 1]) / r2], axis=-1)
    w_grid = hemisphere_directions(p.normal, u)
    w_env, pe_env = p.environment.sample(p.pairs(STREAM_FS_MIS_ENV, k))
    w = np.concatenate([w_grid, w_env])
    cos = w @ p.normal
    pe = np.concatenate([p.environment.pdf(w_grid), pe_env])
    cell = np.concatenate([cells, cell_of(p, w_env)])  # a grid sample's own cell, as drawn
    with np.errstate(divide="ignore", invalid="ignore"):
        pg = np.where(total > 0, n * importance[cell] / total, 0.0) * np.maximum(cos, 0.0) / math.pi
        ok = (cos > 0) & (n_grid * pg + k * pe > 0)
        terms = (p.lookup(w[ok]) * (p.visibility(w[ok]) * cos[ok] / math.pi
                                    / (n_grid * pg[ok] + k * pe[ok]))[:, None])
    return p.albedo * terms.sum(axis=0)
