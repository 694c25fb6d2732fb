"""`fs-mis`: Floyd–Steinberg error diffusion made unbiased and combined with environment
sampling (numpy twin of glsl/sampling/fs_mis.glsl).

Of M samples, N_g = M − k come from the pixel's importance grid and k (environment_samples)
from the environment (fsgl/sampling/env.py); the two are combined with the balance
heuristic, as `mis` combines `brdf` and `env`.

- Scan grid: cells of 4 × 4 cells of the paper's R1 × R2 grid (scan_grid), N_c of them
  (4 × 16 by default): a sixteenth of the paper's lookups; finer grids and a descent
  inside the cells measured no better (docs/tried/fs-mis.md).
- Importance: I = luminance(Lenv_c · albedo) at the cell centre, Lenv_c the map
  box-averaged to 32 texels around (EnvironmentMap.importance_map, its nearest texel), so
  a sun counts in the texel it lies in, not only where a centre falls on it. Then clamped
  to CLAMP times its mean: a sun's cells would otherwise take nearly every grid sample,
  and the sky, with its occlusion, would get none; the environment samples are the ones
  that find the sun.
- Cells: one-dimensional error diffusion along the serpentine scan with a random initial
  error U ∈ [0, 1) per pixel and pass: sample m goes to the first cell, in scan order,
  whose running sum C exceeds (m + U)·S/N_g (S = ΣI). This is systematic sampling: each
  cell's expected count is exactly N_g·I/S, whatever U's pattern, so the estimate is
  unbiased, and the samples stay as stratified along the scan as the diffusion's.
  Decisions use (m + U)·S < C·N_g (no division), in float32 in the same order as the
  GLSL, so both pick the same cells. Each sample is a uniform point of its cell, so the
  grid density in solid angle is p_g(ω) = N_c·I_cell·cos θ / (π S).
- Environment samples: `env`'s piecewise-bilinear sampling (fsgl.envmap.SamplingTables)
  of k points of a Hammersley set shifted by one random offset per pixel and pass
  (Cranley–Patterson rotation). Each point is uniform, so each sample has env's density
  and the estimate stays unbiased; together they stratify the map's rows, so a sun gets
  its share of the k samples give or take one, not a binomial count — on a sunny map
  that count's spread was most of `mis`'s error.
- Each sample contributes Lenv·v·(cos θ/π) / (N_g p_g + k p_e); times the albedo.
  Unbiased wherever N_g p_g + k p_e > 0, i.e. wherever the map has radiance (p_e > 0
  there), up to float32 rounding of the running sums.

On a glossy pixel (docs/conventions.md 6) the grid lies in the primary square of BSDF
sampling (fsgl.materials.bsdf): I = luminance(Lenv · a) at each centre's direction, a its
sample weight and Lenv the map itself (a glossy lobe is narrower than the importance map's
box), clamped and then raised by GLOSSY_FLOOR times the mean; grid samples are uniform
points of their cells mapped by BSDF sampling, and p_g sums the cell density at each
lobe's preimage of ω (glossy_terms).

Random numbers: stream STREAM_FS_MIS_GRID gives U, then per grid sample in the order of m
the two coordinates of its point; STREAM_FS_MIS_ENV gives the environment points' shift
(rand01, rand01).
"""

from __future__ import annotations

import math
import numpy as np

from fsgl.envmap import luminance
from fsgl.hemisphere import hemisphere_directions, orthonormal_frame
from fsgl.materials.bsdf import primary_preimages
from fsgl.sampling.grid import cell_centres, systematic_cells
from fsgl.sampling.light_blocks import LightBlocks
from fsgl.sampling.random import STREAM_FS_MIS_ENV, STREAM_FS_MIS_GRID, rand01_many
from fsgl.sampling.shading import PixelPass
from fsgl.shared_constants import FS_MIS_CLAMP, FS_MIS_GLOSSY_FLOOR, FS_MIS_SCAN_CELL, INV_2_32

CLAMP = np.float32(FS_MIS_CLAMP)  # a cell's importance is at most this many times the mean
# A glossy pixel's cells all get this many times the mean (before the clamp) on top: a
# defensive share of plain BSDF sampling (a third of the grid samples when nothing is
# clamped), for the directions that the centres misjudge -- an occluder in front of a light,
# a small light between two centres. docs/tried/glossy.md has the shares measured.
GLOSSY_FLOOR = np.float32(FS_MIS_GLOSSY_FLOOR)


def environment_samples(spp: int) -> int:
    """k, the environment samples among M; the rest, M − k, come from the grid."""
    return max(1, spp // 2)


def shifted_hammersley(count: int, shift: np.ndarray) -> np.ndarray:
    """(count, 2) float32 points (RI(j), j/count) + ``shift`` mod 1, RI the base-2 radical
    inverse: each point uniform (the shift is), together stratified along both axes."""
    j = np.arange(count, dtype=np.uint32)
    reversed_bits = np.zeros(count, np.uint32)
    for bit in range(32):
        reversed_bits |= ((j >> np.uint32(bit)) & np.uint32(1)) << np.uint32(31 - bit)
    points = np.stack([reversed_bits.astype(np.float32) * np.float32(INV_2_32),
                       j.astype(np.float32) / np.float32(count)], -1) + shift.astype(np.float32)
    return (points - np.floor(points)).astype(np.float32)


def scan_grid(grid: tuple[int, int]) -> tuple[int, int]:
    """fs-mis's cells: 4 × 4 cells of the paper's ``grid`` each (at least one along an axis)."""
    return max(1, grid[0] // FS_MIS_SCAN_CELL), max(1, grid[1] // FS_MIS_SCAN_CELL)


def serpentine_order(grid: tuple[int, int]) -> np.ndarray:
    """Flat cell indices in the scan order: row i1 forward when even, backward when odd."""
    r1, r2 = grid
    cells = np.arange(r1 * r2).reshape(r1, r2)
    cells[1::2] = cells[1::2, ::-1]
    return cells.reshape(-1)


def primary_coordinates(p: PixelPass, w: np.ndarray) -> np.ndarray:
    """(K, 2) primary-sample coordinates of directions ``w`` (the cosine warp inverted)."""
    t, b = orthonormal_frame(p.normal)
    z = w @ p.normal
    return np.stack([np.clip(1.0 - z * z, 0.0, 1.0), np.mod(np.arctan2(w @ b, w @ t) / (2 * math.pi), 1.0)], -1)


def cell_of(grid: tuple[int, int], u: np.ndarray) -> np.ndarray:
    """The grid cell (flat, row-major) whose primary-sample cell holds ``u`` (K, 2)."""
    r1, r2 = grid
    return (np.minimum((u[:, 0] * r1).astype(np.int64), r1 - 1) * r2
            + np.minimum((u[:, 1] * r2).astype(np.int64), r2 - 1))


def cell_importance(p: PixelPass) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.float32]:
    """(clamped I per scan cell, the scan order, the running float32 sum of I along it, the
    sum S₀ of I before the clamp)."""
    grid = scan_grid(p.grid)
    n = grid[0] * grid[1]
    u = cell_centres(grid).reshape(-1, 2)
    if p.glossy:  # the map at the centres' directions of BSDF sampling, times their weights
        centres, weight, pdf = p.bsdf.sample(u)
        weight = np.where((pdf > 0)[:, None], weight, 0.0)
        radiance = p.lookup(centres).astype(np.float64)
    else:
        centres, weight = hemisphere_directions(p.normal, u), p.albedo
        radiance = p.environment.importance_radiance(centres).astype(np.float64)
    importance = luminance((radiance * weight).astype(np.float32)).astype(np.float32)
    order = serpentine_order(grid)
    total = np.add.accumulate(importance, dtype=np.float32)[-1]  # row-major, as the GLSL adds
    ceiling = np.float32(np.float32(CLAMP * total) / np.float32(n))
    floor_share = np.float32(np.float32(GLOSSY_FLOOR * total) / np.float32(n)) if p.glossy else np.float32(0)
    importance = (np.minimum(importance, ceiling) + floor_share).astype(np.float32)
    return importance, order, np.add.accumulate(importance[order], dtype=np.float32), total


def glossy_terms(p: PixelPass, w: np.ndarray, pe: np.ndarray, importance: np.ndarray, total: np.float32,
                 n_grid: int, k: int, lights: LightBlocks | None = None, n_lights: int = 0) -> np.ndarray:
    """Σ f·cos·Lenv·v / (N_g p_g + k p_e + n p_l) on a glossy pixel, whose grid lies in the
    primary square of BSDF sampling: p_g sums the grid's density at each lobe's preimage of
    ω (fsgl.materials.bsdf.primary_preimages); p_l is the n light samples' density
    (fsgl.sampling.light_blocks; `fs-product` only)."""
    grid = scan_grid(p.grid)
    n = grid[0] * grid[1]
    pre = primary_preimages(p.bsdf, w)
    diffuse_cell = cell_of(grid, np.nan_to_num(pre.diffuse))
    glossy_cell = cell_of(grid, np.nan_to_num(pre.glossy))
    with np.errstate(divide="ignore", invalid="ignore"):
        pg = np.where(total > 0, n * (importance[diffuse_cell] * pre.diffuse_density
                                      + importance[glossy_cell] * pre.glossy_density) / total, 0.0)
        f = p.bsdf.eval(w)
        denominator = n_grid * pg + k * pe
        if n_lights:
            denominator = denominator + n_lights * lights.density(p, w, pe)
        ok = (denominator > 0) & (f.max(axis=1) > 0)
        terms = f[ok] * p.lookup(w[ok]) * (p.visibility(w[ok]) / denominator[ok])[:, None]
    return terms.sum(axis=0)


def estimate(p: PixelPass, lights: LightBlocks | None = None) -> np.ndarray:
    """The pixel's estimate; ``lights``: `fs-product`'s light blocks on a glossy pixel, whose
    samples then take some of the k environment samples (fsgl.sampling.light_blocks)."""
    grid = scan_grid(p.grid)
    n = grid[0] * grid[1]
    k = environment_samples(p.spp)
    n_grid = p.spp - k
    importance, order, running, unclamped = cell_importance(p)
    total = running[-1]
    n_lights = lights.samples(k, unclamped, n) if lights is not None and p.glossy else 0
    k -= n_lights
    draws = rand01_many(p.stream(STREAM_FS_MIS_GRID), 1 + 2 * n_grid)[0]
    cells = systematic_cells(importance, order, running, n_grid, draws[0])
    r1, r2 = grid
    u_grid = (np.stack([cells // r2, cells % r2], -1) + draws[1:1 + 2 * len(cells)].reshape(-1, 2)) / [r1, r2]
    w_grid = p.bsdf.sample(u_grid)[0] if p.glossy else hemisphere_directions(p.normal, u_grid)
    w_env, pe_env = p.environment.sample(shifted_hammersley(k, p.pairs(STREAM_FS_MIS_ENV, 1)[0]))
    w = np.concatenate([w_grid, w_env])
    if p.glossy:
        pe = np.concatenate([p.environment.pdf(w_grid), pe_env])
        if n_lights:
            w_lights, pe_lights = lights.sample(p, n_lights)
            w, pe = np.concatenate([w, w_lights]), np.concatenate([pe, pe_lights])
        return glossy_terms(p, w, pe, importance, total, n_grid, k, lights, n_lights)
    cos = w @ p.normal
    pe = np.concatenate([p.environment.pdf(w_grid), pe_env])
    cell = np.concatenate([cells, cell_of(grid, primary_coordinates(p, w_env))])  # a grid sample's own cell
    with np.errstate(divide="ignore", invalid="ignore"):
        pg = np.where(total > 0, n * importance[cell] / total, 0.0) * np.maximum(cos, 0.0) / math.pi
        ok = (cos > 0) & (n_grid * pg + k * pe > 0)
        terms = (p.lookup(w[ok]) * (p.visibility(w[ok]) * cos[ok] / math.pi
                                    / (n_grid * pg[ok] + k * pe[ok]))[:, None])
    return p.albedo * terms.sum(axis=0)
