"""Environment maps: loading, validation, the docs/conventions.md lookup convention, and sampling data.

Directions map to the equirect image as Mitsuba 3's ``envmap`` does (docs/conventions.md section 3):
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
from typing import Any, Callable, Iterator

import numpy as np

from fsgl import colour, shared_constants
from fsgl.errors import FsglError
from fsgl.image_io import ImageReader
from fsgl.scene import Environment

LUMINANCE = np.array([shared_constants.LUMINANCE_R, shared_constants.LUMINANCE_G, shared_constants.LUMINANCE_B],
                     dtype=np.float32)  # Rec.709
CONSTANT_MAP_SIZE = (8, 16)  # a constant environment is a small uniform map
# Brighter texels are refused (a corrupt file, or a wrong scale): the sun is ~1e9 in
# these units, and below 1e18 sums over a grid and their squares stay finite in float32.
MAX_RADIANCE = 1e18
BAND_TEXELS = 1 << 22  # a map file is read in bands of about this many texels (48 MiB RGB)
# Sampling tables are built in bands of about this many texels: each float64 temporary of a
# band is 8 MiB, so a band's ~6 of them stay small next to the float32 tables themselves.
TABLE_BAND_TEXELS = 1 << 20
BELOW_ONE = np.float32(shared_constants.BELOW_ONE)  # the largest float32 below 1

BLURRED_WIDTH = 64  # texels of EnvironmentMap.blurred around the equator: 5.6°, a 16x64 grid cell
IMPORTANCE_WIDTH = 32  # EnvironmentMap.importance_map: 11.25° texels, about half a scan cell of fs-mis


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
    def load(env: Environment, limits: "MapLimits | None" = None) -> "EnvironmentMap":
        """The validated map of ``env`` times its scale; a map file too big for ``limits``
        (a GL context's, see ``MapLimits.of``) is averaged down to fit, with a warning."""
        if env.constant is not None:
            rgb = np.broadcast_to(np.asarray(env.constant, np.float32), CONSTANT_MAP_SIZE + (3,))
            return EnvironmentMap(_scaled(rgb, env.scale, "environment.constant"), env.rotation_deg)
        assert env.path is not None
        path = Path(env.path)
        return EnvironmentMap(_scaled(read_radiance(path, limits), env.scale, str(path)), env.rotation_deg)

    # -- lookup (numpy twin of the GLSL) ---------------------------------------------------------
    def world_to_local(self) -> np.ndarray:
        """R_y(−rotation_deg) (docs/conventions.md 3)."""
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
        return bilinear_uv(self.radiance, u, v)

    # -- importance sampling data --------------------------------------------------------------
    def blurred(self, width: int = BLURRED_WIDTH) -> np.ndarray:
        """(width / 2, width, 3): box averages of the radiance where the map is at least as
        wide, else the map resampled bilinearly at those texels (as lookups see it)."""
        if self.width >= width:
            rows = np.linspace(0, self.height, width // 2 + 1).round().astype(np.int64)
            cols = np.linspace(0, self.width, width + 1).round().astype(np.int64)
            return _box_average(self.radiance, rows, cols).astype(np.float32)
        u = (np.arange(width) + 0.5) / width
        v = np.arange(width // 2) / (width // 2 - 1)
        return bilinear_uv(self.radiance, u[None, :], v[:, None])

    def importance_map(self) -> np.ndarray:
        """fs-mis's importance (glsl: env_importance): the map box-averaged to
        IMPORTANCE_WIDTH texels around, so a sun counts in the texel it lies in whether or
        not a cell centre falls on it."""
        return self.blurred(IMPORTANCE_WIDTH)

    def sampling_weights(self, first: int = 0, last: int | None = None) -> np.ndarray:
        """(last − first, W) float64 weights of the texel rows first … last − 1 (all rows by
        default) for the piecewise-bilinear sampling density.

        Texel (r, c) weighs its luminance times sin θ_r, θ_r = π r / (H − 1) the polar angle
        of its row (Mitsuba 3's envmap does the same), interpolated between the texels as
        the radiance is; so the density follows the map as the renderer sees it. The pole
        rows, where sin θ is 0, weigh sin θ of half a row instead: every texel with
        luminance keeps a positive weight, so the density is positive wherever the bilinear
        radiance is. Zero everywhere only if the map is black. Each weight depends on its
        texel alone: rows taken in bands equal the whole map's bit for bit.
        """
        h = self.height
        theta = np.arange(h) * (math.pi / (h - 1))  # all rows, then sliced: the same sines for any band
        sin_theta = np.maximum(np.sin(theta), math.sin(0.5 * math.pi / (h - 1)))[first:last]
        return luminance(self.radiance[first:last]).astype(np.float64) * sin_theta[:, None]


@dataclass(frozen=True)
class MapLimits:
    """The largest environment map a GL context takes.

    The map's W × H texels and its conditional CDF ((H − 1) × (W + 1) float32, fewer) are
    buffer textures (fsgl/passes/lighting.py) of at most ``max_texels`` texels each
    (GL_MAX_TEXTURE_BUFFER_SIZE; llvmpipe 2^27: 16384 × 8192 exactly). ``max_width`` and
    ``max_block_bytes`` are the limits of the map when it was a 2D texture and its CDF a
    storage block (llvmpipe: 16384 wide, 128 MiB, so at most 4096 × 2048 after halving);
    kept, so that llvmpipe still averages a larger map down rather than upload 2 GiB for it.
    These are the only limits on a map's size: on the host, beyond the radiance itself, a
    map kept whole needs its float32 tables (conditional CDF and node pdf, 8 bytes a texel)
    plus bands of about TABLE_BAND_TEXELS texels (SamplingTables.of, the upload in bands):
    1040 MiB for 16384 × 8192 (tools/bench_envmap_memory.py).
    """

    max_width: int
    max_block_bytes: int
    max_texels: int = 1 << 62  # no buffer-texture limit unless given

    @staticmethod
    def of(ctx: Any) -> "MapLimits":
        from fsgl.gl.buffer_textures import max_texels  # GL only where a context is at hand
        return MapLimits(int(ctx.info["GL_MAX_TEXTURE_SIZE"]), int(ctx.info["GL_MAX_SHADER_STORAGE_BLOCK_SIZE"]),
                         max_texels(ctx))

    def fits(self, height: int) -> bool:
        width = 2 * height
        return (width <= self.max_width and height * (width + 1) * 4 <= self.max_block_bytes
                and width * height <= self.max_texels)  # (H - 1)(W + 1) < W H: the CDF fits too

    def fitting_height(self, height: int) -> int:
        """``height`` halved (rounding up) until a map of that height fits."""
        while height > 2 and not self.fits(height):
            height = (height + 1) // 2
        return height


def read_radiance(path: Path, limits: MapLimits | None = None) -> np.ndarray:
    """Validated (H, W, 3) float32 radiance of an equirect map file, read in bands.

    A file with other primaries than Rec.709 (an EXR ``chromaticities`` attribute) is
    converted to Rec.709 band by band, as Mitsuba 3 reads it (fsgl/colour.py). A map too
    big for ``limits`` is averaged down (box filter over blocks of texels, which keeps the
    mean radiance) to the first halving that fits, with a warning; the full-size map is
    never held in memory.
    """
    with ImageReader(path) as image:
        if not image.is_float:
            raise FsglError(f"{path}: {image.format_name} with {image.pixel_type} pixels holds display "
                            f"values, not radiance; use an .exr or .hdr map")
        _check_shape(image.height, image.width, str(path))
        height = limits.fitting_height(image.height) if limits is not None else image.height
        row_edges = np.arange(height + 1) * image.height // height
        col_edges = np.arange(2 * height + 1) * image.width // (2 * height)
        rows_per_band = max(1, BAND_TEXELS // (image.width * (row_edges[1] - row_edges[0])))
        to_rec709 = colour.to_rec709(image.chromaticities, str(path))
        repair = _Repair(to_rec709 if image.channels >= 3 else None)  # gray is luminance in any primaries
        radiance = np.empty((height, 2 * height, 3), np.float32)
        for first in range(0, height, rows_per_band):
            last = min(height, first + rows_per_band)
            band = repair(image.rows(int(row_edges[first]), int(row_edges[last]), channels=3), in_place=True)
            if height != image.height:
                band = _box_average(band, row_edges[first:last + 1] - row_edges[first], col_edges)
            radiance[first:last] = band
    repair.warn(str(path))
    if height != image.height:
        assert limits is not None
        warnings.warn(f"{path}: a {image.width}x{image.height} map exceeds this OpenGL driver's limits "
                      f"(textures {limits.max_width} wide, storage blocks of "
                      f"{limits.max_block_bytes / 2**20:.0f} MiB, buffer textures of {limits.max_texels} texels); "
                      f"averaged down to {2 * height}x{height}",
                      stacklevel=3)
    return radiance


def validate_radiance(pixels: np.ndarray, source: str, scale: float = 1.0) -> np.ndarray:
    """Checks and repairs of a radiance map (H, W, C), times ``scale``: (H, W, 3) float32,
    finite, >= 0 and at most MAX_RADIANCE, or FsglError. Repairs come with a warning."""
    pixels = np.asarray(pixels)
    if pixels.dtype == np.bool_ or not np.issubdtype(pixels.dtype, np.number) \
            or np.issubdtype(pixels.dtype, np.complexfloating):
        raise FsglError(f"{source}: texels must be real numbers, not {pixels.dtype}")
    if pixels.ndim != 3 or pixels.shape[2] < 1:
        raise FsglError(f"{source}: an environment map is (height, width, channels), got shape {pixels.shape}")
    _check_shape(pixels.shape[0], pixels.shape[1], source)
    repair = _Repair()
    rgb = repair(pixels)
    repair.warn(source)
    return _scaled(rgb, scale, source)


def _check_shape(height: int, width: int, source: str) -> None:
    if height < 2 or width < 2:
        raise FsglError(f"{source}: an environment map needs at least 2x2 texels, got {width}x{height}")
    if width != 2 * height:
        raise FsglError(f"{source}: an equirect map is twice as wide as high, got {width}x{height}")


class _Repair:
    """Texel repairs, counted over all bands of one map so that each gets one warning.

    With a ``to_rec709`` matrix (fsgl/colour.py) the texels are converted between the two
    repairs: NaN and Inf channels are zeroed first, so that one does not spoil a texel's
    other channels; negative results (colours outside Rec.709's gamut) are then clamped to 0
    as negative file texels are. Mitsuba 3 keeps them; they are where the two differ.
    """

    def __init__(self, to_rec709: np.ndarray | None = None) -> None:
        self.to_rec709 = to_rec709
        self.non_finite = 0
        self.negative = 0
        self.most_negative = 0.0

    def __call__(self, pixels: np.ndarray, in_place: bool = False) -> np.ndarray:
        """(..., C) texels -> (..., 3) float32 with the repairs applied: a new array, or
        ``pixels`` itself where ``in_place`` and it is already float32 RGB."""
        with np.errstate(over="ignore", invalid="ignore"):  # beyond float32: Inf, repaired below
            if pixels.shape[-1] <= 2:  # gray (+ alpha): repeated to RGB
                rgb = np.repeat(pixels[..., :1].astype(np.float32), 3, axis=-1)
            else:  # alpha and further channels are not radiance
                rgb = np.array(pixels[..., :3], dtype=np.float32, copy=None if in_place else True)
        if self.to_rec709 is not None:
            self._zero_non_finite(rgb)
            colour.convert(rgb, self.to_rec709)
        low, high = float(rgb.min()), float(rgb.max())  # NaN propagates: one pass, no masks
        if low >= 0 and math.isfinite(high):
            return rgb
        self._zero_non_finite(rgb)
        negative = rgb < 0
        if negative.any():
            self.negative += int(negative.any(axis=-1).sum())
            self.most_negative = min(self.most_negative, float(rgb.min()))
            rgb[negative] = 0.0
        return rgb

    def _zero_non_finite(self, rgb: np.ndarray) -> None:
        bad = ~np.isfinite(rgb)
        if bad.any():
            self.non_finite += int(bad.any(axis=-1).sum())
            rgb[bad] = 0.0

    def warn(self, source: str) -> None:
        if self.non_finite:
            warnings.warn(f"{source}: {self.non_finite} texels are NaN or Inf; set to 0", stacklevel=3)
        if self.negative:
            # Lossy EXR compression (DWA, B44) leaves small negative values in real HDRIs.
            warnings.warn(f"{source}: {self.negative} texels are negative; clamped to 0 "
                          f"(most negative {self.most_negative:.3g})", stacklevel=3)


def _box_average(band: np.ndarray, row_edges: np.ndarray, col_edges: np.ndarray) -> np.ndarray:
    """Means of the blocks of ``band`` between consecutive row and column edges."""
    rows = _bin_sums(band, row_edges, axis=0) / np.diff(row_edges).astype(np.float32)[:, None, None]
    return _bin_sums(rows, col_edges, axis=1) / np.diff(col_edges).astype(np.float32)[None, :, None]


def _bin_sums(a: np.ndarray, edges: np.ndarray, axis: int) -> np.ndarray:
    sizes = np.diff(edges)
    if (sizes == sizes[0]).all():  # equal bins: strided slices add ~20x faster than reduceat
        step = int(sizes[0])
        index = [slice(None)] * a.ndim
        shape = list(a.shape)
        shape[axis] = len(sizes)
        total = np.zeros(shape, a.dtype)
        for k in range(step):
            index[axis] = slice(int(edges[0]) + k, int(edges[-1]), step)
            total += a[tuple(index)]
        return total
    return np.add.reduceat(a, edges[:-1], axis=axis)


def _scaled(rgb: np.ndarray, scale: float, source: str) -> np.ndarray:
    """``rgb`` times ``scale``, refused beyond MAX_RADIANCE; a black result is announced."""
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is what the check below reports
        radiance = np.ascontiguousarray(rgb * np.float32(scale), dtype=np.float32)
    peak = float(radiance.max())
    if not peak <= MAX_RADIANCE:
        scaled = f" after scale {scale:g}" if scale != 1 else ""
        raise FsglError(f"{source}: radiance reaches {peak:.3g}{scaled}, more than the {MAX_RADIANCE:.0e} "
                        f"fsgl takes (a corrupt file, or a wrong scale?)")
    if peak == 0:
        warnings.warn(f"{source}: the environment is black{' (scale 0)' if scale == 0 else ''}; "
                      f"only lights and emissive surfaces will show", stacklevel=3)
    return radiance


def bilinear_uv(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``image`` (H, W, ...) interpolated at map coordinates (u, v) exactly as Mitsuba 3's
    envmap does: x = u·W − ½ wrapping around, y = v·(H − 1) clamped; float32 out."""
    h, w = image.shape[:2]
    x = np.asarray(u, dtype=np.float64) * w - 0.5
    y = np.clip(np.asarray(v, dtype=np.float64) * (h - 1), 0.0, h - 1)
    x0, y0 = np.floor(x), np.floor(y)
    extra = (None,) * (image.ndim - 2)
    fx, fy = (x - x0)[(...,) + extra], (y - y0)[(...,) + extra]
    c0, c1 = np.mod(x0, w).astype(np.int64), np.mod(x0 + 1, w).astype(np.int64)
    r0 = y0.astype(np.int64)
    r1 = np.minimum(r0 + 1, h - 1)
    img = image.astype(np.float64)
    top = img[r0, c0] * (1 - fx) + img[r0, c1] * fx
    bottom = img[r1, c0] * (1 - fx) + img[r1, c1] * fx
    return (top * (1 - fy) + bottom * fy).astype(np.float32)


def cdf_search(cdf: np.ndarray, count: int, xi: np.ndarray) -> np.ndarray:
    """Largest i in [0, count) with cdf[i] <= xi, per xi: the GLSL binary search (ENV_SEARCH)."""
    return np.clip(np.searchsorted(cdf[1:count], xi, side="right"), 0, count - 1)


def cdf_remainder(xi: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """float32 (xi − lo)/(hi − lo) in [0, 1) where the step lo..hi has width, else ½:
    where xi lies in the step it fell in (env_remainder in GLSL)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(hi > lo, np.clip((xi - lo) / (hi - lo), 0, BELOW_ONE), np.float32(0.5)).astype(np.float32)


def sample_linear(xi: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x in [0, 1) with density ∝ (1 − x)·a + x·b (a, b ≥ 0) for uniform ``xi``, float32.

    The inverse CDF in the form of pbrt-v4's SampleLinear, which stays accurate when a and
    b are nearly equal; a = b (also 0 = 0) gives x = xi."""
    xi, a, b = (np.asarray(x, np.float32) for x in (xi, a, b))
    root = np.sqrt((np.float32(1) - xi) * a * a + xi * b * b)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(a + root > 0, xi * (a + b) / (a + root), xi)
    return np.minimum(np.where(a == b, xi, x), BELOW_ONE).astype(np.float32)


@dataclass(frozen=True)
class SamplingTables:
    """The piecewise-bilinear (u, v) distribution of an environment map, float32 as on the GPU.

    The density at (u, v) is ``node_pdf`` (H, W) interpolated as the radiance is
    (:func:`bilinear_uv`): between four texels it is bilinear, and it integrates to 1 over
    the unit square. The map's W × (H − 1) interpolation cells — cell (k, j) spans the
    texel rows k, k + 1 and columns j, j + 1 (mod W), u ∈ [(j + ½)/W, (j + 3/2)/W),
    v ∈ [k/(H − 1), (k + 1)/(H − 1)) — are chosen by ``marginal_cdf`` (H entries, over the
    H − 1 rows of cells) and ``conditional_cdf`` (H − 1, W + 1), with probabilities their
    integrals; the point inside a cell follows its bilinear density exactly (v first, from
    its marginal, then u). A direction's solid-angle pdf is the density / (2π² sin θ).

    The float64 arithmetic runs in bands of rows (from_rows), so that building the tables
    of an H × W map holds, beyond the map, little more than these float32 arrays: 8 bytes
    a texel (1 GiB for 16384 × 8192, where the whole-map float64 build peaked at 6 GiB).
    """

    marginal_cdf: np.ndarray
    conditional_cdf: np.ndarray
    node_pdf: np.ndarray

    @staticmethod
    def of(envmap: EnvironmentMap, band_rows: int | None = None) -> "SamplingTables":
        """Tables for ``envmap``'s sampling weights, built in bands of rows (from_rows)."""
        return SamplingTables.from_rows(envmap.sampling_weights, envmap.height, envmap.width, band_rows)

    @staticmethod
    def build(weights: np.ndarray, band_rows: int | None = None) -> "SamplingTables":
        """Tables for texel weights (H, W) such as EnvironmentMap.sampling_weights()."""
        weights = np.asarray(weights)
        return SamplingTables.from_rows(lambda first, last: weights[first:last], *weights.shape, band_rows)

    @staticmethod
    def from_rows(weight_rows: "WeightRows", height: int, width: int,
                  band_rows: int | None = None) -> "SamplingTables":
        """Tables for the weights that ``weight_rows(first, last)`` gives for texel rows
        first … last − 1, taken ``band_rows`` rows at a time (about TABLE_BAND_TEXELS texels
        by default): float64 arithmetic per band, only the float32 tables kept whole.

        Every step is elementwise or along a row except the total of the row sums (for the
        marginal CDF and the node pdf), so a second pass scales the node pdf once the total
        is known; the tables equal those of the whole map's arrays, bit for bit, for any
        band size (tests/test_envmap_tables.py keeps that whole-map build as the oracle).
        """
        band = band_rows or max(1, TABLE_BAND_TEXELS // width)
        conditional = np.empty((height - 1, width + 1), np.float32)
        row_sums, weight_sum = _conditional_rows(weight_rows, conditional, band)
        if not weight_sum > 0:  # black map: uniform tables, and it contributes nothing anyway
            def unit_rows(first: int, last: int) -> np.ndarray:
                return np.ones((last - first, width))
            weight_rows = unit_rows
            row_sums, _ = _conditional_rows(weight_rows, conditional, band)
        total = row_sums.sum()
        marginal = np.concatenate([[0.0], np.cumsum(row_sums) / total])
        marginal[-1] = 1.0
        node_scale = width * (height - 1) / total  # cells of area 1 / (W (H − 1))
        node_pdf = np.empty((height, width), np.float32)
        for first, last in _bands(height, band):
            node_pdf[first:last] = np.asarray(weight_rows(first, last), dtype=np.float64) * node_scale
        return SamplingTables(marginal.astype(np.float32), conditional, node_pdf)

    # -- numpy twin of glsl/lighting/env_sampling.glsl ------------------------------------------
    def sample_uv(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Primary samples xi (..., 2) -> map (u, v) (..., 2) and the (u, v) density."""
        xi = np.asarray(xi, dtype=np.float32)
        h, w = self.node_pdf.shape
        rows = h - 1
        row = cdf_search(self.marginal_cdf, rows, xi[..., 1])
        cond = self.conditional_cdf[row]
        col = np.clip((cond[..., 1:w] <= xi[..., :1]).sum(axis=-1), 0, w - 1)
        r0, r1 = self.marginal_cdf[row], self.marginal_cdf[row + 1]
        c0 = np.take_along_axis(cond, col[..., None], -1)[..., 0]
        c1 = np.take_along_axis(cond, col[..., None] + 1, -1)[..., 0]
        return self.cell_point(row, col, cdf_remainder(xi[..., 1], r0, r1), cdf_remainder(xi[..., 0], c0, c1))

    def cell_point(self, row: np.ndarray, col: np.ndarray, dv: np.ndarray,
                   du: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The point of cell (row, col) at uniforms (dv, du) that follows the cell's bilinear
        density, as (u, v) (..., 2), and the (u, v) density there (env_cell_point in GLSL)."""
        h, w = self.node_pdf.shape
        right = np.where(col + 1 == w, 0, col + 1)
        p00, p01 = self.node_pdf[row, col], self.node_pdf[row, right]
        p10, p11 = self.node_pdf[row + 1, col], self.node_pdf[row + 1, right]
        t = sample_linear(dv, p00 + p01, p10 + p11)
        left_edge, right_edge = p00 + t * (p10 - p00), p01 + t * (p11 - p01)
        s = sample_linear(du, left_edge, right_edge)
        u = np.mod((col + np.float32(0.5) + s) / np.float32(w), np.float32(1)).astype(np.float32)
        v = ((row + t) / np.float32(h - 1)).astype(np.float32)
        return np.stack([u, v], axis=-1), (left_edge + s * (right_edge - left_edge)).astype(np.float32)

    def pdf_uv(self, uv: np.ndarray) -> np.ndarray:
        return bilinear_uv(self.node_pdf, uv[..., 0], uv[..., 1])


WeightRows = Callable[[int, int], np.ndarray]  # (first, last) -> weights (last − first, W) of those texel rows


def _bands(count: int, band: int) -> Iterator[tuple[int, int]]:
    for first in range(0, count, band):
        yield first, min(count, first + band)


def _conditional_rows(weight_rows: WeightRows, conditional: np.ndarray, band: int) -> tuple[np.ndarray, float]:
    """Fills ``conditional`` (H − 1, W + 1) float32 band by band; returns the float64 sums of
    the cell rows and a sum of the weights (rows where bands meet counted twice: only whether
    it is positive matters)."""
    cell_rows, w = conditional.shape[0], conditional.shape[1] - 1
    row_sums = np.empty(cell_rows)
    weight_sum = 0.0
    for first, last in _bands(cell_rows, band):
        weights = np.asarray(weight_rows(first, last + 1), dtype=np.float64)  # cell row k spans texel rows k, k + 1
        weight_sum += float(weights.sum())
        rows = weights[:-1] + weights[1:]
        cells = 0.25 * (rows + np.roll(rows, -1, axis=1))  # each cell's mean weight
        sums = cells.sum(axis=1)
        cdf = np.cumsum(cells, axis=1)
        cdf /= np.maximum(sums, 1e-300)[:, None]
        cdf[sums <= 0] = np.arange(1, w + 1) / w  # unreachable rows
        cdf[:, -1] = 1.0
        conditional[first:last, 0] = 0.0
        conditional[first:last, 1:] = cdf
        row_sums[first:last] = sums
    return row_sums, weight_sum


def uv_to_direction(uv: np.ndarray) -> np.ndarray:
    """Map (u, v) -> map-space unit directions (docs/conventions.md 3)."""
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
