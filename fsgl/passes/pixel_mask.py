"""The pixels that a masked lighting pass shades (anti-aliasing's edge passes): a texture
of them, which the fragment shader reads, and the tiles that hold any, which are drawn.

A draw over the whole viewport runs the start of the lighting shader at every pixel, even
where the mask then discards it, and a render's edge passes shade 1-2% of its pixels. On
llvmpipe, a 256x256 Duck view's edge pass with its mask emptied took 18 ms drawn over the
viewport and 4 ms drawn as the tiles of its 900-1200 edge pixels: two triangles for each
tile of TILE x TILE pixels that holds a masked pixel, the other tiles run nothing."""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.gl.texel_textures import texel_texture

# Pixels a side: llvmpipe shades 4x4 blocks, and an edge is a line of pixels, so a larger
# tile would shade more pixels around it for nothing.
TILE = 4

# The corners of a tile's two triangles, in tiles: (0, 0) (1, 0) (1, 1), (0, 0) (1, 1) (0, 1).
_QUAD = np.array([[0, 0], [1, 0], [1, 1], [0, 0], [1, 1], [0, 1]], np.float64)

# The viewport's corners as one triangle (the unmasked passes), in clip space.
FULLSCREEN_CORNERS = np.array([[-1, -1], [3, -1], [-1, 3]], np.float32)


def tile_corners(pixels: np.ndarray, tile: int = TILE) -> np.ndarray:
    """(6·T, 2) float32 clip-space corners of two triangles for each of the T tiles of
    ``pixels`` ((H, W) bool, row 0 = top) that hold a True pixel; the tiles are the
    viewport's from its lower-left corner (GL window coordinates), the last ones cut by the
    viewport's edge."""
    h, w = pixels.shape
    rows, columns = -(-h // tile), -(-w // tile)
    padded = np.zeros((rows * tile, columns * tile), bool)
    padded[:h, :w] = pixels[::-1]  # GL rows: row 0 at the bottom
    held = padded.reshape(rows, tile, columns, tile).any(axis=(1, 3))
    tile_row, tile_column = np.nonzero(held)
    origin = np.stack([tile_column, tile_row], axis=-1).astype(np.float64)
    window = (origin[:, None, :] + _QUAD[None]) * tile  # (T, 6, 2) window pixels
    clip = window / np.array([w, h]) * 2.0 - 1.0
    return clip.reshape(-1, 2).astype(np.float32)


@dataclass
class PixelMask:
    """The texture of the masked pixels (one byte each, GL rows) and the vertex buffer of
    their tiles' triangles (``vertices`` of them; none where no pixel is masked)."""

    texture: moderngl.Texture
    corners: moderngl.Buffer | None
    vertices: int

    @staticmethod
    def of(ctx: moderngl.Context, pixels: np.ndarray) -> "PixelMask":
        """The mask of ``pixels`` ((H, W) bool, row 0 = top)."""
        h, w = pixels.shape
        texture = texel_texture(ctx, w, h, 1, "f1", pixels[::-1].astype(np.uint8).tobytes())
        corners = tile_corners(pixels)
        buffer = ctx.buffer(corners.tobytes()) if len(corners) else None  # moderngl refuses empty buffers
        return PixelMask(texture, buffer, len(corners))

    def release(self) -> None:
        self.texture.release()
        if self.corners is not None:
            self.corners.release()
