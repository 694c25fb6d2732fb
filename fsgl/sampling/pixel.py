"""Whole-pixel estimators in numpy: what the lighting shader computes for one pixel.

Given a shading point (normal, albedo), its pixel, the environment and a visibility
function, :meth:`PixelEstimator.estimate` returns the lighting pass's value for that
pixel with the same seed and pass: the same random streams, directions, densities and
weights, for every sampler of the registry (each sampler's own module does the work).
Use it to test the GLSL, or as a CPU renderer of single pixels for any integrand.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fsgl.envmap import EnvironmentMap
from fsgl.sampling.registry import get_sampler
from fsgl.sampling.shading import EnvironmentSampling, PixelPass, ShadingPoint, Visibility

__all__ = ["PixelEstimator", "ShadingPoint", "Visibility"]


@dataclass
class PixelEstimator:
    env: EnvironmentMap
    environment: EnvironmentSampling = field(init=False)

    def __post_init__(self) -> None:
        self.environment = EnvironmentSampling(self.env)

    def estimate(self, sampler: str, point: ShadingPoint, spp: int, grid: tuple[int, int] = (16, 64),
                 seed: int = 0, pass_index: int = 0, visibility: Visibility | None = None,
                 grid_shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """The shader's estimate for one pixel and pass; (3,) float64. ``grid_shift`` moves
        the grid points from their cell centres, in cells (fsgl.pass_plan.grid_shift)."""
        p = PixelPass(self.environment, point, spp, tuple(grid), seed, pass_index,
                      visibility or point.visibility_of_surface, tuple(grid_shift))
        return get_sampler(sampler).estimate(p)
