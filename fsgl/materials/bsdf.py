"""The BSDF of a shading point, in numpy: f·cos, its sampling and its pdf, for every
material kind (fsgl/materials/material.py); twin of glsl/materials/bsdf.glsl.

Every kind is a mixture of at most two lobes: a Lambertian one of colour ``diffuse_color``
and a GGX one (fsgl/materials/ggx.py) whose Fresnel is 1 times ``specular`` (conductor) or
Schlick's of F0 (pbr, specular-glossiness). Sampling chooses a lobe with u1 -- the Lambertian with probability
``diffuse_probability``, u1 rescaled to [0, 1) -- so that one primary square [0, 1)² maps to
all directions; the pdf of a direction is the mixture's, p_d cos/pi + (1 - p_d) p_ggx,
which keeps every estimator that divides by it unbiased whichever lobe drew it.

Directions are world vectors; ``wo`` points to the eye, and the frame is the shading
normal's (fsgl/hemisphere.py's, the one the cosine warp uses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsgl.envmap import luminance
from fsgl.hemisphere import cosine_warp, orthonormal_frame
from fsgl.materials import ggx
from fsgl.materials.material import CONDUCTOR, DIFFUSE, SPECULAR_GLOSSINESS, BsdfParams
from fsgl.shared_constants import DIELECTRIC_F0, VIEW_MIN_COS


@dataclass(frozen=True)
class Bsdf:
    """The BSDF of one shading point: its parameters, shading normal and view direction."""

    params: BsdfParams
    normal: np.ndarray  # (3,) unit shading normal
    wo: np.ndarray      # (3,) unit direction to the eye

    @staticmethod
    def at(params: BsdfParams, normal: np.ndarray, wo: np.ndarray) -> "Bsdf":
        """The BSDF seen along ``wo``, bent to a cosine of at least VIEW_MIN_COS with the
        shading normal (a normal map or an interpolated normal may face away from the eye;
        glsl/lighting/surface.glsl does the same)."""
        n = np.asarray(normal, np.float64)
        wo = np.asarray(wo, np.float64)
        c = float(wo @ n)
        if c < VIEW_MIN_COS:
            wo = wo + (VIEW_MIN_COS - c) * n
            wo = wo / np.linalg.norm(wo)
        return Bsdf(params, n, wo)

    # -- the frame --------------------------------------------------------------------------
    @property
    def frame(self) -> np.ndarray:
        """(3, 3) rows tangent, bitangent, normal."""
        t, b = orthonormal_frame(self.normal)
        return np.stack([t, b, self.normal])

    def local(self, w: np.ndarray) -> np.ndarray:
        return np.asarray(w, np.float64) @ self.frame.T

    def world(self, local: np.ndarray) -> np.ndarray:
        return local @ self.frame

    # -- the lobes --------------------------------------------------------------------------
    @property
    def cos_o(self) -> float:
        return float(self.wo @ self.normal)

    @property
    def color(self) -> np.ndarray:
        return np.asarray(self.params.color, np.float64)

    @property
    def has_specular(self) -> bool:
        return self.params.kind != DIFFUSE

    @property
    def f0(self) -> np.ndarray:
        """The specular lobe's Fresnel at normal incidence (pbr: mix(0.04, base, metallic);
        specular-glossiness: its specular colour)."""
        if self.params.kind == SPECULAR_GLOSSINESS:
            return np.asarray(self.params.specular, np.float64)
        return DIELECTRIC_F0 + (self.color - DIELECTRIC_F0) * self.params.metallic

    def fresnel(self, cos_d: np.ndarray) -> np.ndarray:
        """(K, 3) Fresnel of the specular lobe for wo·h = cos_d."""
        if self.params.kind == CONDUCTOR:
            return np.broadcast_to(self.color, (len(cos_d), 3))
        f0 = self.f0
        return f0 + (1.0 - f0) * schlick_weight(cos_d)[:, None]

    def diffuse_color(self, cos_d: np.ndarray) -> np.ndarray:
        """(K, 3) the Lambertian lobe's colour (f = it / pi): the albedo; pbr:
        (1 - metallic) (1 - F_dielectric(wo·h)) base; specular-glossiness: (1 - F(wo·h))
        c_diff; conductor: 0."""
        kind = self.params.kind
        if kind == DIFFUSE:
            return np.broadcast_to(self.color, (len(cos_d), 3))
        if kind == CONDUCTOR:
            return np.zeros((len(cos_d), 3))
        if kind == SPECULAR_GLOSSINESS:
            return (1.0 - self.fresnel(cos_d)) * self.color
        dielectric = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * schlick_weight(cos_d)
        return (1.0 - self.params.metallic) * (1.0 - dielectric)[:, None] * self.color

    @property
    def diffuse_probability(self) -> float:
        """p_d: the share of samples the Lambertian lobe draws: 1 diffuse, 0 conductor,
        pbr: its weight at h = n over both weights, by luminance."""
        kind = self.params.kind
        if kind in (DIFFUSE, CONDUCTOR):
            return 1.0 if kind == DIFFUSE else 0.0
        cos_o = np.array([self.cos_o])
        diffuse = float(luminance(self.diffuse_color(cos_o)[0]))
        specular = float(luminance(self.fresnel(cos_o)[0]))
        return diffuse / (diffuse + specular) if diffuse + specular > 0.0 else 0.0

    # -- the interface ----------------------------------------------------------------------
    def eval(self, wi: np.ndarray) -> np.ndarray:
        """(K, 3) f(wo, wi) · cos_i for world directions wi (K, 3); 0 below the shading normal."""
        wi = np.asarray(wi, np.float64).reshape(-1, 3)
        cos_i = wi @ self.normal
        lo = self.local(self.wo)
        li = self.local(wi)
        h = ggx.half_vector(lo, li)
        cos_d = np.clip(h @ lo, 0.0, 1.0)
        value = self.diffuse_color(cos_d) * (np.maximum(cos_i, 0.0) / np.pi)[:, None]
        if self.has_specular:
            alpha = self.params.alpha
            cos_o = self.cos_o
            with np.errstate(invalid="ignore", divide="ignore"):
                microfacet = np.where(cos_i > 0.0, ggx.ndf(h[:, 2], alpha) * ggx.smith_g1(np.float64(cos_o), alpha)
                                      * ggx.smith_g1(cos_i, alpha) / (4.0 * cos_o), 0.0)
            value = value + self.fresnel(cos_d) * microfacet[:, None]
        return np.where((cos_i > 0.0)[:, None], value, 0.0)

    def pdf(self, wi: np.ndarray) -> np.ndarray:
        """(K,) the mixture's solid-angle density of sampling world directions wi."""
        wi = np.asarray(wi, np.float64).reshape(-1, 3)
        cos_i = wi @ self.normal
        p_d = self.diffuse_probability
        density = p_d * np.maximum(cos_i, 0.0) / np.pi
        if p_d < 1.0:
            h = ggx.half_vector(self.local(self.wo), self.local(wi))
            density = density + (1.0 - p_d) * ggx.reflection_pdf(self.cos_o, h[:, 2], self.params.alpha)
        return np.where(cos_i > 0.0, density, 0.0)

    def sample(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Directions for primary samples u (K, 2) in [0, 1)², their weights f·cos / pdf
        (K, 3) and pdfs (K,). Diffuse: the cosine warp of u, weight the albedo exactly."""
        u = np.asarray(u, np.float64).reshape(-1, 2)
        p_d = self.diffuse_probability
        if self.params.kind == DIFFUSE:
            wi = self.world(cosine_warp(u))
            return wi, np.broadcast_to(self.color, (len(u), 3)), np.maximum(wi @ self.normal, 0.0) / np.pi
        diffuse = u[:, 0] < p_d
        u_lobe = u.copy()
        with np.errstate(invalid="ignore", divide="ignore"):
            u_lobe[:, 0] = np.where(diffuse, u[:, 0] / p_d, (u[:, 0] - p_d) / (1.0 - p_d))
        u_lobe[:, 0] = np.minimum(u_lobe[:, 0], np.nextafter(1.0, 0.0))
        lo = self.local(self.wo)
        local = np.where(diffuse[:, None], cosine_warp(u_lobe),
                         ggx.reflect(lo, ggx.sample_visible_normal(lo, u_lobe, self.params.alpha)))
        wi = self.world(local)
        pdf = self.pdf(wi)
        value = self.eval(wi)
        with np.errstate(invalid="ignore", divide="ignore"):
            weight = np.where((pdf > 0.0)[:, None], value / np.where(pdf > 0.0, pdf, 1.0)[:, None], 0.0)
        return wi, weight, pdf


@dataclass(frozen=True)
class Preimages:
    """Where BSDF sampling's primary square maps to given directions, lobe by lobe: the
    Lambertian lobe's point ``diffuse`` (K, 2) with its share of the density of ω,
    ``diffuse_density`` = p_d · cos/π, and the GGX lobe's ``glossy``, ``glossy_density`` =
    (1 − p_d) · pdf_ggx (0 where the lobe cannot reach ω). A sampler whose density over the
    square is q(u) draws ω with density Σ q(u_lobe) · density_lobe (fs-mis's grid)."""

    diffuse: np.ndarray
    diffuse_density: np.ndarray
    glossy: np.ndarray
    glossy_density: np.ndarray


def primary_preimages(bsdf: Bsdf, wi: np.ndarray) -> Preimages:
    """Bsdf.sample inverted, for world directions ``wi`` (K, 3)."""
    wi = np.asarray(wi, np.float64).reshape(-1, 3)
    p_d = bsdf.diffuse_probability
    li = bsdf.local(wi)
    cos_i = li[:, 2]
    azimuth = np.mod(np.arctan2(li[:, 1], li[:, 0]) / (2.0 * np.pi), 1.0)
    diffuse = np.stack([p_d * np.clip(1.0 - cos_i * cos_i, 0.0, 1.0), azimuth], axis=1)
    diffuse_density = np.where(cos_i > 0.0, p_d * np.maximum(cos_i, 0.0) / np.pi, 0.0)
    glossy = np.zeros_like(diffuse)
    glossy_density = np.zeros(len(wi))
    if p_d < 1.0:
        lo = bsdf.local(bsdf.wo)
        h = ggx.half_vector(lo, li)
        u = ggx.visible_normal_primary(lo, h, bsdf.params.alpha)
        glossy = np.stack([p_d + (1.0 - p_d) * u[:, 0], u[:, 1]], axis=1)
        glossy_density = np.where(cos_i > 0.0, (1.0 - p_d) * ggx.reflection_pdf(bsdf.cos_o, h[:, 2], bsdf.params.alpha), 0.0)
    return Preimages(diffuse, diffuse_density, glossy, glossy_density)


def schlick_weight(cos_d: np.ndarray) -> np.ndarray:
    """(1 - cos)^5, Schlick's Fresnel weight."""
    x = 1.0 - np.clip(cos_d, 0.0, 1.0)
    x2 = x * x
    return x2 * x2 * x
