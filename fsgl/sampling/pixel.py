"""Whole-pixel estimators in numpy: the twins of glsl/lighting/estimators.glsl and
grid_estimators.glsl, for every sampler of design.md section 7.

Given a shading point (normal, albedo), its pixel, the environment and a visibility
function, ``estimate_pixel`` returns what the lighting shader computes for that pixel
with the same seed and pass: the same random streams, directions, densities and weights.
Use it to test the GLSL, or as a CPU renderer of single pixels for any integrand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from fsgl.envmap import (EnvironmentMap, SamplingTables, direction_to_uv, luminance,
                         solid_angle_pdf, uv_to_direction)
from fsgl.frames import hemisphere_directions
from fsgl.sampling import sample
from fsgl.sampling.grid import cell_centres
from fsgl.sampling.random import (STREAM_BRDF, STREAM_DITHER, STREAM_ENV, STREAM_MIS_BRDF,
                                  STREAM_MIS_ENV, STREAM_REFERENCE, STREAM_RESAMPLE, pcg_next,
                                  rand01_many, seed_for)

GOLDEN_RATIO_32 = 0x9E3779B9
R2_STEP = np.array([3242174889, 2447445413], dtype=np.uint64)  # R2 in 0.32 fixed point
Visibility = Callable[[np.ndarray], np.ndarray]  # (K, 3) world directions -> (K,) in {0, 1}


@dataclass
class ShadingPoint:
    normal: np.ndarray      # unit shading normal
    albedo: np.ndarray      # (3,)
    pixel: tuple[int, int]  # (i right, j down)
    geometric: np.ndarray | None = None  # defaults to the shading normal

    def visibility_of_surface(self, w: np.ndarray) -> np.ndarray:
        """Nothing but the surface itself occludes: directions below it are blocked."""
        g = self.normal if self.geometric is None else self.geometric
        return (w @ np.asarray(g, np.float64) > 0).astype(np.float64)


@dataclass
class PixelEstimator:
    env: EnvironmentMap
    tables: SamplingTables = field(init=False)

    def __post_init__(self) -> None:
        self.tables = SamplingTables.build(self.env.sampling_weights())

    # -- densities and directions ----------------------------------------------------------------
    def env_sample(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        uv, pdf_uv = self.tables.sample_uv(xi)
        return self.env.to_world(uv_to_direction(uv.astype(np.float64))), solid_angle_pdf(pdf_uv, uv[..., 1])

    def env_pdf(self, w: np.ndarray) -> np.ndarray:
        uv = direction_to_uv(self.env.to_local(w))
        return solid_angle_pdf(self.tables.pdf_uv(uv), uv[..., 1])

    # -- the estimators ----------------------------------------------------------------------------
    def estimate(self, sampler: str, point: ShadingPoint, spp: int, grid: tuple[int, int] = (16, 64),
                 seed: int = 0, pass_index: int = 0, visibility: Visibility | None = None,
                 grid_shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """The shader's estimate for one pixel and pass; (3,) float64. ``grid_shift`` moves
        the grid points from their cell centres, in cells (fsgl.renderer.grid_shift)."""
        vis = visibility or point.visibility_of_surface
        pass_seed = (seed + pass_index * GOLDEN_RATIO_32) & 0xFFFFFFFF
        streams = lambda stream: seed_for(np.array(point.pixel), pass_seed, stream)  # noqa: E731
        n, albedo = np.asarray(point.normal, np.float64), np.asarray(point.albedo, np.float64)
        if sampler == "brdf":
            w = hemisphere_directions(n, _pairs(streams(STREAM_BRDF), spp))
            return albedo * (self.env.lookup(w) * vis(w)[:, None]).mean(axis=0)
        if sampler == "env":
            w, pe = self.env_sample(_pairs(streams(STREAM_ENV), spp))
            cos = w @ n
            ok = (cos > 0) & (pe > 0)
            terms = self.env.lookup(w[ok]) * (vis(w[ok]) * cos[ok] / math.pi / pe[ok])[:, None]
            return albedo * terms.sum(axis=0) / spp
        if sampler == "mis":
            nb, ne = (spp + 1) // 2, spp // 2
            return albedo * (self._mis_brdf(point, _pairs(streams(STREAM_MIS_BRDF), nb), nb, ne, vis)
                             + self._mis_env(point, _pairs(streams(STREAM_MIS_ENV), ne), nb, ne, vis))
        if sampler == "reference":
            state = seed_for(np.array(point.pixel), seed & 0xFFFFFFFF, STREAM_REFERENCE)
            shifts = []
            for _ in range(4):
                word, state = pcg_next(state)
                shifts.append(int(word))
            pairs = max(1, spp // 2)
            k = np.arange(pass_index * pairs, (pass_index + 1) * pairs, dtype=np.uint64)
            u_b, u_e = _r2(k, shifts[0:2]), _r2(k, shifts[2:4])
            return albedo * (self._mis_brdf(point, u_b, pairs, pairs, vis)
                             + self._mis_env(point, u_e, pairs, pairs, vis))
        return self._grid(sampler, point, spp, grid, streams, vis, grid_shift)

    def _mis_brdf(self, point: ShadingPoint, u: np.ndarray, nb: int, ne: int, vis: Visibility) -> np.ndarray:
        w = hemisphere_directions(point.normal, u)
        pb = np.maximum(0.0, w @ point.normal) / math.pi
        ok = pb > 0
        w, pb = w[ok], pb[ok]
        return (self.env.lookup(w) * (vis(w) * pb / (nb * pb + ne * self.env_pdf(w)))[:, None]).sum(axis=0)

    def _mis_env(self, point: ShadingPoint, u: np.ndarray, nb: int, ne: int, vis: Visibility) -> np.ndarray:
        w, pe = self.env_sample(u)
        pb = np.maximum(0.0, w @ point.normal) / math.pi
        ok = (pb > 0) & (pe > 0)
        w, pb, pe = w[ok], pb[ok], pe[ok]
        return (self.env.lookup(w) * (vis(w) * pb / (nb * pb + ne * pe))[:, None]).sum(axis=0)

    def _grid(self, sampler: str, point: ShadingPoint, spp: int, grid: tuple[int, int],
              streams: Callable[[int], np.ndarray], vis: Visibility,
              grid_shift: tuple[float, float]) -> np.ndarray:
        albedo = np.asarray(point.albedo, np.float64)
        u = cell_centres(grid) + np.asarray(grid_shift, np.float64) / np.asarray(grid, np.float64)
        w = hemisphere_directions(point.normal, u.reshape(-1, 2))
        radiance = self.env.lookup(w).astype(np.float64)
        importance = luminance((radiance * albedo).astype(np.float32)).reshape(grid)
        stream = {"dither": STREAM_DITHER, "resample": STREAM_RESAMPLE}.get(sampler)
        rng = None if stream is None else int(streams(stream))
        selection = sample(sampler, importance, spp, rng)
        cells = selection.cells
        weights = selection.weights.astype(np.float64) * vis(w[cells])
        return albedo * (weights[:, None] * radiance[cells]).sum(axis=0)


def _pairs(state: np.ndarray, count: int) -> np.ndarray:
    """``count`` successive (rand01, rand01) pairs of one stream, as vec2(rand01, rand01)."""
    return rand01_many(state, 2 * count)[0].reshape(count, 2)


def _r2(k: np.ndarray, shift: list[int]) -> np.ndarray:
    x = (np.asarray(shift, np.uint64)[None, :] + k[:, None] * R2_STEP[None, :]) & np.uint64(0xFFFFFFFF)
    return ((x >> np.uint64(8)).astype(np.float32) * np.float32(1.0 / 16777216.0)).astype(np.float32)
