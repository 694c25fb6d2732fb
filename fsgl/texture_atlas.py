"""Images packed into one texture, in shelves: the alpha of cut-out materials for shadow rays
(fsgl/visibility/bvh_alpha.py) and the emission of emissive surfaces for their light
(fsgl/emitters.py), read by glsl/common/atlas.glsl, which filters and wraps each image as
the G-buffer's sampler does (bilinear at the base level).

A place is (x, y, width, height) in texels, row 0 an image's top (glTF's v = 0), as the
G-buffer's textures store them.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.errors import FsglError
from fsgl.materials import Texture

Place = tuple[int, int, int, int]
WRAP_CODES = {"repeat": 0, "clamp_to_edge": 1, "mirrored_repeat": 2}  # glsl/common/atlas.glsl's


def pack_atlas(images: list[np.ndarray], max_side: int, what: str) -> tuple[np.ndarray, list[Place]]:
    """``images`` (H, W, C), one dtype and C, in shelves of one (H', W', C) image, tallest
    first, and each image's place; a 1 x 1 zero image where there are none. ``what`` names
    them in the one-line error where they do not fit ``max_side`` a side."""
    if not images:
        return np.zeros((1, 1, 1), np.uint8), []
    sizes = [image.shape[:2] for image in images]
    width = min(max_side, max(max(w for _, w in sizes), int(np.ceil(np.sqrt(sum(h * w for h, w in sizes))))))
    places: list[Place | None] = [None] * len(images)
    x = y = shelf = 0
    for index in sorted(range(len(images)), key=lambda i: -sizes[i][0]):
        h, w = sizes[index]
        if w > max_side:
            raise FsglError(f"{what}: a texture {w} texels wide is wider than this OpenGL driver's {max_side}")
        if x + w > width:
            x, y, shelf = 0, y + shelf, 0
        places[index] = (x, y, w, h)
        x, shelf = x + w, max(shelf, h)
    height = y + shelf
    if height > max_side:
        raise FsglError(f"{what}: the textures need a {width}x{height} atlas, more than this OpenGL driver's "
                        f"{max_side} a side; use smaller textures")
    atlas = np.zeros((height, width, images[0].shape[2]), images[0].dtype)
    for image, (px, py, w, h) in zip(images, places):  # type: ignore[misc]
        atlas[py:py + h, px:px + w] = image
    return atlas, places  # type: ignore[return-value]


def sampler_rows(texture: Texture | None, place: Place | None) -> np.ndarray:
    """(4, 4) float32 of a material record (glsl/common/atlas.glsl's arguments): [place],
    [wrap s, wrap t, 0, 0] (WRAP_CODES) and the texture transform's two rows (Texture.uv_matrix);
    identity rows where there is no texture."""
    rows = np.zeros((4, 4), np.float32)
    if texture is not None and place is not None:
        rows[0] = place
        rows[1, :2] = [WRAP_CODES[mode] for mode in texture.wrap]
        rows[2:4, :3] = texture.uv_matrix()[:2]
    else:
        rows[2:4, :3] = np.eye(3)[:2]
    return rows


@dataclass(frozen=True, eq=False)
class AtlasBuffers:
    """Per-triangle and per-material records (storage buffers) and an atlas on one GL
    context, bound at the fixed bindings and unit of the GLSL that reads them."""

    triangles: moderngl.Buffer
    materials: moderngl.Buffer
    atlas: moderngl.Texture
    bindings: tuple[int, int, int]  # the triangles' and materials' storage bindings, the atlas's unit
    count: int                      # triangles

    @staticmethod
    def upload(ctx: moderngl.Context, triangles: np.ndarray, materials: np.ndarray, atlas: np.ndarray,
               bindings: tuple[int, int, int]) -> "AtlasBuffers":
        """``atlas`` (H, W, C): uint8 as normalised texels (texelFetch reads x / 255), else float32."""
        h, w, c = atlas.shape
        dtype = "f1" if atlas.dtype == np.uint8 else "f4"
        texture = ctx.texture((w, h), c, np.ascontiguousarray(atlas).tobytes(), dtype=dtype)
        texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        return AtlasBuffers(ctx.buffer(np.ascontiguousarray(triangles, np.float32).tobytes()),
                            ctx.buffer(np.ascontiguousarray(materials, np.float32).tobytes()), texture, bindings,
                            len(triangles))

    def bind(self) -> None:
        self.triangles.bind_to_storage_buffer(self.bindings[0])
        self.materials.bind_to_storage_buffer(self.bindings[1])
        self.atlas.use(self.bindings[2])

    def release(self) -> None:
        for obj in (self.triangles, self.materials, self.atlas):
            obj.release()
