"""What one pixel's numpy estimator sees: the shading point, the environment and its
sampling tables, the pass's random streams and a visibility function.

Every sampler's numpy twin (fsgl/sampling/<name>.py) is written against these, as its
GLSL twin (glsl/sampling/<name>.glsl) is written against glsl/lighting/.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import numpy as np

from fsgl.envmap import (EnvironmentMap, SamplingTables, direction_to_uv, solid_angle_pdf,
                         uv_to_direction)
from fsgl.materials import BsdfParams
from fsgl.materials.bsdf import Bsdf
from fsgl.materials.material import DIFFUSE
from fsgl.product_tables import ProductTables
from fsgl.sampling.random import rand01_many, seed_for
from fsgl.shared_constants import GOLDEN_RATIO_32  # a new seed per pass, as in glsl/lighting/pixel_sampling.glsl

Visibility = Callable[[np.ndarray], np.ndarray]  # (K, 3) world directions -> (K,) in {0, 1}


@dataclass
class ShadingPoint:
    normal: np.ndarray      # unit shading normal
    albedo: np.ndarray      # (3,): a Lambertian surface's, where ``material`` is None
    pixel: tuple[int, int]  # (i right, j down)
    geometric: np.ndarray | None = None  # defaults to the shading normal
    material: BsdfParams | None = None   # the surface's BSDF (fsgl.materials); None: Lambertian albedo
    wo: np.ndarray | None = None         # unit direction to the eye; None: along the normal

    @property
    def bsdf(self) -> Bsdf:
        """The BSDF seen from the eye (fsgl.materials.bsdf, twin of glsl/materials/bsdf.glsl)."""
        params = self.material or BsdfParams(DIFFUSE, tuple(float(a) for a in self.albedo))
        return Bsdf.at(params, np.asarray(self.normal, np.float64),
                       np.asarray(self.normal if self.wo is None else self.wo, np.float64))

    def visibility_of_surface(self, w: np.ndarray) -> np.ndarray:
        """Nothing but the surface itself occludes: directions below it are blocked."""
        g = self.normal if self.geometric is None else self.geometric
        return (w @ np.asarray(g, np.float64) > 0).astype(np.float64)


@dataclass
class EnvironmentSampling:
    """The map and its importance-sampling tables (glsl/lighting/env_sampling.glsl)."""

    env: EnvironmentMap
    tables: SamplingTables = field(init=False)
    importance: np.ndarray = field(init=False)  # EnvironmentMap.importance_map (glsl: env_importance)

    def __post_init__(self) -> None:
        self.tables = SamplingTables.of(self.env)
        self.importance = self.env.importance_map()

    @cached_property
    def product(self) -> ProductTables:
        """fs-product's tables (fsgl.product_tables), built when first asked for."""
        return ProductTables.of(self.tables, self.env.radiance)

    def importance_radiance(self, w: np.ndarray) -> np.ndarray:
        """The importance map at world directions ``w`` (..., 3), its nearest texel: each
        texel is the box average over its own footprint, so this is the importance of the
        box that ``w`` lies in (and one fetch on the GPU, not four)."""
        uv = direction_to_uv(self.env.to_local(w)).astype(np.float32)
        texels = self.importance
        height, width = texels.shape[:2]
        rows = np.minimum((uv[..., 1] * np.float32(height)).astype(np.int64), height - 1)
        cols = np.minimum((uv[..., 0] * np.float32(width)).astype(np.int64), width - 1)
        return texels[rows, cols]

    def sample(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World directions for primary samples ``xi`` (K, 2) and their solid-angle pdfs."""
        uv, pdf_uv = self.tables.sample_uv(xi)
        return self.env.to_world(uv_to_direction(uv.astype(np.float64))), solid_angle_pdf(pdf_uv, uv[..., 1])

    def pdf(self, w: np.ndarray) -> np.ndarray:
        uv = direction_to_uv(self.env.to_local(w))
        return solid_angle_pdf(self.tables.pdf_uv(uv), uv[..., 1])


@dataclass(frozen=True)
class PixelPass:
    """One pixel in one pass: the arguments of every sampler's numpy ``estimate``."""

    environment: EnvironmentSampling
    point: ShadingPoint
    spp: int                          # M of this pass
    grid: tuple[int, int]
    seed: int
    pass_index: int
    visibility: Visibility
    grid_shift: tuple[float, float]   # grid points' offset from their cell centres, in cells

    @property
    def normal(self) -> np.ndarray:
        return np.asarray(self.point.normal, np.float64)

    @property
    def albedo(self) -> np.ndarray:
        """The Lambertian colour of a diffuse point (the samplers that factor it out)."""
        return np.asarray(self.bsdf.color, np.float64)

    @cached_property
    def bsdf(self) -> Bsdf:
        return self.point.bsdf

    @property
    def glossy(self) -> bool:
        """Whether the point is other than diffuse (fs-mis and fs-product take `mis` there)."""
        return self.bsdf.params.kind != DIFFUSE

    def lookup(self, w: np.ndarray) -> np.ndarray:
        return self.environment.env.lookup(w)

    def stream(self, stream: int) -> np.ndarray:
        """The pixel's random stream ``stream`` in this pass (``pass_rng`` in GLSL)."""
        pass_seed = (self.seed + self.pass_index * GOLDEN_RATIO_32) & 0xFFFFFFFF
        return seed_for(np.array(self.point.pixel), pass_seed, stream)

    def pairs(self, stream: int, count: int) -> np.ndarray:
        """``count`` successive (rand01, rand01) pairs of a stream, as vec2(rand01, rand01)."""
        return rand01_many(self.stream(stream), 2 * count)[0].reshape(count, 2)
