"""Texture gutters: the texels outside every UV island, filled from the islands nearby.

A texture atlas keeps its UV islands apart with gutters, often black. No lookup inside a
triangle reads a gutter texel at the base level, but a mip level averages gutter and
island texels where they share a block, and a footprint that reaches past a triangle's edge
(at a seam, at a silhouette, at grazing angles) reads what lies beyond it: the black shows
as dark texels along seams and outlines. Before its mip chain is built, a texture's gutters
are filled as bakers pad them ("margin", "extend"): each texel outside the islands takes the
value of its nearest island texel, so that every level averages island colours only. The
island texels, every one that a bilinear lookup inside a triangle can touch, keep their
values exactly; a texture whose gutters an exporter already padded changes little.

``island_mask`` is the numpy twin of the G-buffer's GL rasterisation of the islands
(fsgl/passes/uv_islands.py), for tests: a texel is in an island where the square of one
texel about its centre meets a triangle (a bilinear lookup reads the texels whose centres
lie less than a texel away, along each axis, from its point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Textures above this many texels keep their gutters (the fill holds two int32 indices a
# texel: 16k x 16k would take 2 GiB).
MAX_FILLED_TEXELS = 1 << 26


@dataclass(frozen=True)
class GutterFill:
    """Where each gutter texel of one island layout takes its value from: the nearest island
    texel (chessboard distance). Textures of one layout (a model's maps) share it."""

    gutter: tuple[np.ndarray, np.ndarray]   # rows, columns of the gutter texels
    source: tuple[np.ndarray, np.ndarray]   # rows, columns of the island texel each copies

    @staticmethod
    def of(islands: np.ndarray) -> "GutterFill | None":
        """The fill of ``islands`` (H, W) bool; None where there is nothing to fill (no
        gutter texel, or no island texel to fill from)."""
        if islands.all() or not islands.any():
            return None
        from scipy import ndimage  # here: a scene without textures loads without scipy

        nearest = ndimage.distance_transform_cdt(~islands, return_distances=False, return_indices=True)
        gutter = np.nonzero(~islands)
        return GutterFill(gutter, (nearest[0][gutter], nearest[1][gutter]))

    def apply(self, pixels: np.ndarray) -> np.ndarray:
        """A copy of ``pixels`` (H, W, C) with its gutter texels filled; the island texels,
        and the type, unchanged."""
        out = pixels.copy()
        out[self.gutter] = pixels[self.source]
        return out


def island_mask(size: tuple[int, int], triangles: np.ndarray, half: float = 1.0) -> np.ndarray:
    """(H, W) bool: the texels of a (W, H) image whose square of half-side ``half`` texels
    about the centre meets one of ``triangles`` (N, 3, 2) in texture coordinates (u right,
    v down from the top row, 1 = the image's side). Slow (a loop over triangles): the GL
    rasterisation's twin (half = 1)."""
    width, height = size
    mask = np.zeros((height, width), bool)
    for triangle in np.asarray(triangles, np.float64) * (width, height):
        lo = np.maximum(np.floor(triangle.min(axis=0) - half).astype(int), 0)
        hi = np.minimum(np.ceil(triangle.max(axis=0) + half).astype(int), (width, height))
        if (hi <= lo).any():
            continue
        x, y = np.meshgrid(np.arange(lo[0], hi[0]) + 0.5, np.arange(lo[1], hi[1]) + 0.5)
        mask[lo[1]:hi[1], lo[0]:hi[0]] |= square_meets_triangle(np.stack([x, y], axis=-1), triangle, half)
    return mask


def square_meets_triangle(centres: np.ndarray, triangle: np.ndarray, half: float = 1.0) -> np.ndarray:
    """Whether the axis-aligned squares of half-side ``half`` about ``centres`` (..., 2) meet
    ``triangle`` (3, 2): the separating-axis test on x, y and the three edge normals."""
    meets = np.ones(centres.shape[:-1], bool)
    edges = np.roll(triangle, -1, axis=0) - triangle
    axes = [np.array([1.0, 0.0]), np.array([0.0, 1.0])] + [np.array([-e[1], e[0]]) for e in edges]
    for axis in axes:
        projected = triangle @ axis
        reach = half * (abs(axis[0]) + abs(axis[1]))
        centre = centres @ axis
        meets &= (centre - reach <= projected.max()) & (centre + reach >= projected.min())
    return meets


def wrapped_triangles(triangles: np.ndarray, wrap: tuple[str, str]) -> np.ndarray | None:
    """``triangles`` (N, 3, 2) in texture coordinates brought into the image, [0, 1] on each
    axis, as the texture's ``wrap`` modes read them; None where the texture has no gutters
    to fill (a triangle as wide as the image on a repeating axis covers all of it) or no
    simple answer (coordinates past the image on a clamped or mirrored axis).

    On a repeating axis each triangle moves by whole images until its least coordinate lies
    in [0, 1), and gets a copy one image back where it then reaches past 1.
    """
    out = np.asarray(triangles, np.float64)
    for axis, mode in enumerate(wrap):
        values = out[..., axis]
        if mode != "repeat":
            if values.size and (values.min() < -WRAP_SLACK or values.max() > 1.0 + WRAP_SLACK):
                return None
            continue
        low = values.min(axis=1, keepdims=True)
        if values.size and (values.max(axis=1, keepdims=True) - low).max() >= 1.0:
            return None
        out = out.copy()
        out[..., axis] -= np.floor(low)
        crossing = out[..., axis].max(axis=1) > 1.0
        back = out[crossing].copy()
        back[..., axis] -= 1.0
        out = np.concatenate([out, back])
    return out


# How far past the image's edge a clamped coordinate may lie and still count as on it
# (exporters write 1.0000001 and -1e-7).
WRAP_SLACK = 1e-3
