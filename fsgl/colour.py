"""Colour primaries: an RGB map written with other primaries (an EXR's ``chromaticities``
attribute, such as ACEScg's) taken to fsgl's linear Rec.709 (docs/conventions.md 2, 3).

It does what Mitsuba 3 does when it reads such an EXR (src/core/bitmap.cpp, read_openexr):
file RGB -> XYZ -> Rec.709 RGB with the D65 white, by OpenEXR's RGBtoXYZ / XYZtoRGB
matrices, and no chromatic adaptation, so a file's own white does not map to RGB (1, 1, 1)
unless it is D65. pbrt-v4 converts its images the same way.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fsgl.errors import FsglError

# rx ry gx gy bx by wx wy: Rec.709 / sRGB primaries and the D65 white (OpenEXR's default).
REC709 = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)
# Mitsuba 3 takes a file as Rec.709 when the squared distances of its four points to
# Rec.709's add up to less than this, and so does fsgl: such a file is read unchanged.
SAME_PRIMARIES = 1e-6
# Twice the primary triangle's area in (x, y) below which it counts as degenerate; Rec.709's is 0.22.
MIN_DOUBLE_AREA = 1e-6
CONVERT_TEXELS = 1 << 18  # texels converted at a time: float64 temporaries of 6 MiB
FLOAT32_MAX = float(np.finfo(np.float32).max)


def rgb_to_xyz(chromaticities: tuple[float, ...]) -> np.ndarray:
    """(3, 3) float64 matrix from linear RGB with these primaries to CIE XYZ, scaled so that
    RGB (1, 1, 1) is the white with Y = 1 (SMPTE RP 177; OpenEXR's RGBtoXYZ)."""
    x, y = np.asarray(chromaticities, np.float64).reshape(4, 2).T
    primaries = np.stack([x[:3], y[:3], 1 - x[:3] - y[:3]])  # columns: each primary's xyz
    white = np.array([x[3] / y[3], 1.0, (1 - x[3] - y[3]) / y[3]])
    return primaries * np.linalg.solve(primaries, white)[None, :]


REC709_FROM_XYZ = np.linalg.inv(rgb_to_xyz(REC709))


def to_rec709(chromaticities: Any, source: str) -> np.ndarray | None:
    """The (3, 3) matrix taking a file's RGB (column vectors) to linear Rec.709, or None
    where the file is Rec.709 already (no attribute, or one within SAME_PRIMARIES of it):
    then the texels are left alone, bit for bit. A malformed attribute is an FsglError."""
    if chromaticities is None:
        return None
    values = _numbers(chromaticities)
    if values is None:
        shown = repr(chromaticities)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        raise FsglError(f"{source}: its chromaticities attribute must be 8 finite numbers "
                        f"(rx ry gx gy bx by wx wy), got {shown}")
    if sum((a - b) ** 2 for a, b in zip(values, REC709)) < SAME_PRIMARIES:
        return None
    (rx, ry), (gx, gy), (bx, by) = values[0:2], values[2:4], values[4:6]
    if abs((gx - rx) * (by - ry) - (bx - rx) * (gy - ry)) < MIN_DOUBLE_AREA:
        raise FsglError(f"{source}: its chromaticities attribute has collinear primaries "
                        f"({rx:g}, {ry:g}), ({gx:g}, {gy:g}), ({bx:g}, {by:g}): a degenerate triangle")
    if not values[7] > 0:
        raise FsglError(f"{source}: its chromaticities attribute has a white point with y = {values[7]:g}; "
                        f"it must be positive")
    return REC709_FROM_XYZ @ rgb_to_xyz(values)


def convert(rgb: np.ndarray, matrix: np.ndarray) -> None:
    """``matrix`` applied to every texel of the float32 (rows, ..., 3) ``rgb``, in place, in
    float64 a band of rows at a time. Results beyond float32 become ±its largest value, so
    that the radiance check refuses them rather than the repair of Inf texels zeroing them."""
    rows = max(1, CONVERT_TEXELS * 3 // max(1, rgb[0].size))
    for first in range(0, rgb.shape[0], rows):
        band = rgb[first:first + rows]
        band[...] = np.clip(band.astype(np.float64) @ matrix.T, -FLOAT32_MAX, FLOAT32_MAX)


def _numbers(value: Any) -> tuple[float, ...] | None:
    """``value`` as 8 finite floats, or None where it is anything else."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 8:
        return None
    if not all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in value):
        return None
    numbers = tuple(float(v) for v in value)
    return numbers if all(math.isfinite(v) for v in numbers) else None
