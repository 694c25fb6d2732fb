"""Directional albedo: ∫ f(wo, wi) cos_i dω_i over the hemisphere of the shading normal, by
deterministic quadrature -- what a lone convex object shows under a constant environment of
radiance 1 (the furnace test).

Each lobe is integrated in its own sampler's primary square, where the integrand is smooth
however sharp the lobe: the Lambertian lobe through the cosine warp (f_d cos / pdf =
``diffuse_color``), the GGX lobe through the visible normals (f_s cos / pdf, which is
F · G1(wi)). In each square u1 = sin²ψ, ψ on Gauss-Legendre nodes (both warps take √(1 − u1)
as a height, which the substitution makes smooth), and u2 on a midpoint grid (the azimuth is
periodic). What is left is a kink where reflected directions cross the horizon, so the error
falls as 1/resolution²: at the default resolution it is below 5e-5 for every alpha down to
1e-3 and every view (tests/test_bsdf.py compares resolutions).
"""

from __future__ import annotations

import numpy as np

from fsgl.hemisphere import cosine_warp
from fsgl.materials import ggx
from fsgl.materials.bsdf import Bsdf

DEFAULT_RESOLUTION = 256


def directional_albedo(bsdf: Bsdf, resolution: int = DEFAULT_RESOLUTION) -> np.ndarray:
    """(3,) ∫ f·cos dω_i of ``bsdf`` (its view direction as Bsdf.at bent it), on a grid of
    ``resolution`` × 2·``resolution`` nodes per lobe."""
    u, weights = _primary_grid(resolution)
    lo = bsdf.local(bsdf.wo)
    diffuse_local = cosine_warp(u)
    albedo = weights @ bsdf.diffuse_color(_cos_d(lo, diffuse_local))
    if bsdf.has_specular:
        alpha = bsdf.params.alpha
        li = ggx.reflect(lo, ggx.sample_visible_normal(lo, u, alpha))
        h = ggx.half_vector(lo, li)
        above = li[:, 2] > 0.0
        li, h, w = li[above], h[above], weights[above]
        # The GGX lobe alone: eval less the Lambertian lobe, so that this integrates eval.
        lambert = bsdf.diffuse_color(np.clip(h @ lo, 0.0, 1.0)) * (li[:, 2] / np.pi)[:, None]
        specular = bsdf.eval(bsdf.world(li)) - lambert
        pdf = ggx.reflection_pdf(bsdf.cos_o, h[:, 2], alpha)
        albedo = albedo + w @ (specular / pdf[:, None])
    return np.asarray(albedo, np.float64)


def _cos_d(lo: np.ndarray, li: np.ndarray) -> np.ndarray:
    return np.clip(ggx.half_vector(lo, li) @ lo, 0.0, 1.0)


def _primary_grid(resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes u (K, 2) in [0, 1)² and weights (K,) summing to 1: u1 = sin²ψ with ψ on
    Gauss-Legendre nodes of [0, π/2] (du1 = sin 2ψ dψ), u2 at the midpoints of 2·resolution
    cells."""
    x, w = np.polynomial.legendre.leggauss(int(resolution))
    psi = 0.25 * np.pi * (x + 1.0)
    w_psi = 0.25 * np.pi * w * np.sin(2.0 * psi)
    w_psi /= w_psi.sum()  # exactly 1 in total, so a constant integrates to itself
    columns = 2 * int(resolution)
    u1 = np.minimum(np.sin(psi) ** 2, np.nextafter(1.0, 0.0))
    u2 = (np.arange(columns) + 0.5) / columns
    u = np.stack(np.meshgrid(u1, u2, indexing="ij"), axis=-1).reshape(-1, 2)
    return u, np.repeat(w_psi / columns, columns)
