"""Environment maps: loading, validation, the design.md lookup convention, and sampling data.

Directions map to the equirect image as Mitsuba 3's ``envmap`` does (design.md section 3):
u = atan2(x, -z) / 2π wrapped into [0, 1), v = acos(y) / π. Texels are interpolated
bilinearly exactly as Mitsuba's envmap emitter does (measured against mitsuba 3.9):
column coordinate x = u·W − ½ (wrapping around), row coordinate y = v·(H − 1), so row 0
sits on the zenith and row H−1 on the nadir. The GLSL twin is glsl/common/envmap.glsl.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsgl.errors import FsglError
from fsgl.image_io import read_image
from fsgl.scene import Environment

LUMINANCE = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
CONSTANT_MAP_SIZE = (8, 16)  # a constant environment is a small uniform map


def luminance(rgb: np.ndarray) -> np.ndarray:
    return np.asarray(rgb, dtype=np.float32) @ LUMINANCE


@dataclass(frozen=True)
class EnvironmentMap:
    """Validated radiance (H, W, 3) float32, already multiplied by ``scale``."""

    radiance: np.ndarray
    rotation_deg: float = 0.0

    @property
    def height(self) -> int:
        return self.radiance.shape[0]

    @property
    def width(self) -> int:
        return self.radiance.shape[1]

    # -- construction -------------------------------------------------------------------------
    @staticmethod
    def load(env: Environment) -> "EnvironmentMap":
        if env.constant is not None:
            rgb = np.broadcast_to(np.asarray(env.constant, np.float32) * np.float32(env.scale),
                                  CONSTANT_MAP_SIZE + (3,))
            return EnvironmentMap(np.ascontiguousarray(rgb), env.rotation_deg)
        assert env.path is not None
        pixels = read_image(Path(env.path))
        return EnvironmentMap(validate_radiance(pixels, str(env.path)) * np.float32(env.scale),
                              env.rotation_deg)

    # -- lookup (numpy twin of the GLSL) ---------------------------------------------------------
    def world_to_local(self) -> np.ndarray:
        """R_y(−rotation_deg) (design.md 3)."""
        a = math.radians(-self.rotation_deg)
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def to_local(self, directions: np.ndarray) -> np.ndarray:
        """World directions to map space: d_local = R_y(−rotation) · d_world."""
        return np.asarray(directions, dtype=np.float64) @ self.world_to_local().T

    def to_world(self, directions: np.ndarray) -> np.ndarray:
        return np.asarray(directions, dtype=np.float64) @ self.world_to_local()

    def lookup(self, directions: np.ndarray) -> np.ndarray:
        """Bilinear radiance in world directions (..., 3) -> (..., 3) float32."""
        uv = direction_to_uv(self.to_local(directions))
        return self.lookup_uv(uv[..., 0], uv[..., 1])

    def lookup_uv(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        h, w = self.height, self.width
        x = np.asarray(u, dtype=np.float64) * w - 0.5
        y = np.clip(np.asarray(v, dtype=np.float64) * (h - 1), 0.0, h - 1)
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = (x - x0)[..., None], (y - y0)[..., None]
        c0, c1 = np.mod(x0, w).astype(np.int64), np.mod(x0 + 1, w).astype(np.int64)
        r0 = y0.astype(np.int64)
        r1 = np.minimum(r0 + 1, h - 1)
        img = self.radiance.astype(np.float64)
        top = img[r0, c0] * (1 - fx) + img[r0, c1] * fx
        bottom = img[r1, c0] * (1 - fx) + img[r1, c1] * fx
        return (top * (1 - fy) + bottom * fy).astype(np.float32)

    # -- importance sampling data --------------------------------------------------------------
    def sampling_weights(self) -> np.ndarray:
        """(H, W) piecewise-constant sampling weights of the texel cells.

        Cell (r, c) covers u ∈ [c/W, (c+1)/W), v ∈ [r/H, (r+1)/H). Its weight is the largest
        luminance of the texels that the bilinear lookup can reach from inside it (3×3
        neighbourhood), times sin θ of the cell centre, so the pdf is positive wherever the
        radiance is. Zero everywhere only if the map is black.
        """
        lum = luminance(self.radiance).astype(np.float64)
        padded = np.pad(lum, ((1, 1), (0, 0)), mode="edge")
        padded = np.concatenate([padded[:, -1:], padded, padded[:, :1]], axis=1)
        neighbourhood = np.max(np.stack([padded[dy:dy + self.height, dx:dx + self.width]
                                         for dy in range(3) for dx in range(3)]), axis=0)
        # Rows of cells and rows of texels differ in spacing (v·H vs v·(H−1)); the
        # 3×3 max over texel rows is conservative enough for the one-row offset.
        theta = (np.arange(self.height) + 0.5) / self.height * math.pi
        return neighbourhood * np.sin(theta)[:, None]


def validate_radiance(pixels: np.ndarray, source: str) -> np.ndarray:
    """Checks and repairs of a radiance map; repairs are announced with a warning."""
    if pixels.ndim != 3 or pixels.shape[0] < 2 or pixels.shape[1] < 2:
        raise FsglError(f"{source}: an environment map needs at least 2x2 texels")
    h, w, channels = pixels.shape
    if w != 2 * h:
        raise FsglError(f"{source}: an equirect map is twice as wide as high, got {w}x{h}")
    if channels == 1 or channels == 2:  # gray (+ alpha)
        rgb = np.repeat(pixels[..., :1], 3, axis=2)
    else:
        rgb = pixels[..., :3]  # alpha, if any, is not radiance
    rgb = np.array(rgb, dtype=np.float32)
    bad = ~np.isfinite(rgb)
    if bad.any():
        warnings.warn(f"{source}: {int(bad.any(axis=2).sum())} texels are NaN or Inf; set to 0",
                      stacklevel=3)
        rgb[bad] = 0.0
    negative = rgb < 0
    if negative.any():
        # Lossy EXR compression (DWA, B44) leaves small negative values in real HDRIs.
        warnings.warn(f"{source}: {int(negative.any(axis=2).sum())} texels are negative; "
                      f"clamped to 0 (most negative {float(rgb.min()):.3g})", stacklevel=3)
        rgb[negative] = 0.0
    return rgb


@dataclass(frozen=True)
class SamplingTables:
    """Piecewise-constant (u, v) distribution of an environment map, float32 as on the GPU.

    ``marginal_cdf`` (H+1) over rows, ``conditional_cdf`` (H, W+1) per row, both running
    from 0 to 1; ``cell_pdf`` (H, W) is the density in (u, v) (integrates to 1 over the
    unit square). A direction's solid-angle pdf is cell_pdf / (2π² sin θ).
    """

    marginal_cdf: np.ndarray
    conditional_cdf: np.ndarray
    cell_pdf: np.ndarray

    @staticmethod
    def build(weights: np.ndarray) -> "SamplingTables":
        h, w = weights.shape
        weights = np.asarray(weights, dtype=np.float64)
        row_sums = weights.sum(axis=1)
        total = row_sums.sum()
        if total <= 0:  # black map: uniform tables, and it contributes nothing anyway
            weights, row_sums, total = np.ones((h, w)), np.full(h, float(w)), float(h * w)
        conditional = np.zeros((h, w + 1))
        conditional[:, 1:] = np.cumsum(weights, axis=1) / np.maximum(row_sums, 1e-300)[:, None]
        conditional[row_sums <= 0, 1:] = np.arange(1, w + 1) / w  # unreachable rows
        conditional[:, -1] = 1.0
        marginal = np.concatenate([[0.0], np.cumsum(row_sums) / total])
        marginal[-1] = 1.0
        cell_pdf = weights / total * (h * w)
        return SamplingTables(marginal.astype(np.float32), conditional.astype(np.float32),
                              cell_pdf.astype(np.float32))

    # -- numpy twin of glsl/lighting/env_sampling.glsl ------------------------------------------
    def sample_uv(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Primary samples xi (..., 2) -> map (u, v) (..., 2) and the (u, v) density."""
        xi = np.asarray(xi, dtype=np.float32)
        h, w = self.cell_pdf.shape
        # Largest row with cdf[row] <= xi (the GLSL binary search).
        row = np.clip(np.searchsorted(self.marginal_cdf[1:h], xi[..., 1], side="right"), 0, h - 1)
        cond = self.conditional_cdf[row]
        col = np.clip((cond[..., 1:w] <= xi[..., :1]).sum(axis=-1), 0, w - 1)
        r0, r1 = self.marginal_cdf[row], self.marginal_cdf[row + 1]
        c0 = np.take_along_axis(cond, col[..., None], -1)[..., 0]
        c1 = np.take_along_axis(cond, col[..., None] + 1, -1)[..., 0]
        below_one = np.float32(0.99999994)
        with np.errstate(divide="ignore", invalid="ignore"):
            dv = np.where(r1 > r0, np.clip((xi[..., 1] - r0) / (r1 - r0), 0, below_one), 0.5)
            du = np.where(c1 > c0, np.clip((xi[..., 0] - c0) / (c1 - c0), 0, below_one), 0.5)
        uv = np.stack([(col + du) / w, (row + dv) / h], axis=-1)
        return uv, self.cell_pdf[row, col]

    def pdf_uv(self, uv: np.ndarray) -> np.ndarray:
        h, w = self.cell_pdf.shape
        col = np.minimum((uv[..., 0] * w).astype(np.int64), w - 1)
        row = np.minimum((uv[..., 1] * h).astype(np.int64), h - 1)
        return self.cell_pdf[row, col]


def uv_to_direction(uv: np.ndarray) -> np.ndarray:
    """Map (u, v) -> map-space unit directions (design.md 3)."""
    phi, theta = 2 * math.pi * uv[..., 0], math.pi * uv[..., 1]
    return np.stack([np.sin(phi) * np.sin(theta), np.cos(theta), -np.cos(phi) * np.sin(theta)], axis=-1)


def direction_to_uv(d_local: np.ndarray) -> np.ndarray:
    d = d_local / np.linalg.norm(d_local, axis=-1, keepdims=True)
    u = np.mod(np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi), 1.0)
    return np.stack([u, np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / math.pi], axis=-1)


def solid_angle_pdf(pdf_uv: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(u, v) density -> solid-angle density: dω = 2π² sin θ du dv."""
    sin_theta = np.sin(math.pi * np.asarray(v))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(sin_theta > 0, pdf_uv / (2 * math.pi ** 2 * sin_theta), 0.0)
