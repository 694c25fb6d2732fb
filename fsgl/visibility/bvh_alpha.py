"""Cut-out surfaces for `exact` shadow rays: what glsl/visibility/bvh.glsl reads to test a
hit's coverage, any-hit style (fsgl.materials.Pbr's alpha_mode "mask" and "blend").

A hit on a triangle of a cut-out material counts where its coverage a (base_alpha × the
base colour texture's alpha × the vertex alpha, at the hit's texture coordinates) is at
least the cutoff ("mask"), or with probability a ("blend": the ray goes on through the
surface otherwise, so that a pixel's shadow rays average to the transmitted fraction).
The G-buffer's test is glsl/gbuffer/coverage.glsl; both read the same texture alpha
(here bilinear at the base level, there trilinear).

Layout (storage buffers of vec4, fsgl/gl/bindings.py; ``CoverageTables``):

- a stored BVH triangle's word 1 .w (fsgl/visibility/bvh.py) holds 1 + its record's index
  in ``triangles``, 0 for an opaque triangle: ``ALPHA_TRIANGLE_RECORD`` vec4s a record,
  [u0, v0, u1, v1], [u2, v2, material, 0], [a0, a1, a2, 0] (texture coordinates and vertex
  alphas of its corners, ``material`` an index into ``materials``);
- ``materials``: ``ALPHA_MATERIAL_RECORD`` vec4s each, [mode, cutoff, base_alpha, has alpha
  texture], [atlas x, y, width, height], [wrap s, wrap t, 0, 0] (WRAP_CODES), then the two
  rows of the texture transform (Texture.uv_matrix);
- ``atlas``: the alpha channels of the cut-out materials' base colour textures packed into
  one R8 texture, in shelves.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl.bindings import BINDING_ALPHA_MATERIALS, BINDING_ALPHA_TRIANGLES, UNIT_ALPHA_ATLAS
from fsgl.materials import ALPHA_MODES, Pbr, Texture, is_cut_out

ALPHA_TRIANGLE_RECORD = 3
ALPHA_MATERIAL_RECORD = 5
WRAP_CODES = {"repeat": 0, "clamp_to_edge": 1, "mirrored_repeat": 2}


@dataclass(frozen=True, eq=False)
class CoverageTables:
    """The host side: each original triangle's record number + 1 (0: opaque), the two record
    arrays, and the atlas (H, W) uint8."""

    triangle_records: np.ndarray   # (F,) float32
    triangles: np.ndarray          # (T, ALPHA_TRIANGLE_RECORD, 4) float32
    materials: np.ndarray          # (M, ALPHA_MATERIAL_RECORD, 4) float32
    atlas: np.ndarray              # (H, W) uint8

    @staticmethod
    def of(geometry: SceneGeometry, max_side: int) -> "CoverageTables | None":
        """The tables of the scene's cut-out objects, None where it has none. ``max_side``:
        the atlas's largest side (the driver's GL_MAX_TEXTURE_SIZE)."""
        cut_out = [k for k, material in enumerate(geometry.materials) if is_cut_out(material)]
        if not cut_out:
            return None
        mesh = geometry.mesh
        textures: dict[int, Texture] = {}
        for k in cut_out:
            texture = geometry.materials[k].base_color_texture  # type: ignore[union-attr]
            if texture is not None and texture.pixels.shape[2] in (2, 4):  # RGB: alpha 1 throughout
                textures.setdefault(id(texture), texture)
        atlas, places = pack_alpha_atlas(list(textures.values()), max_side)
        uvs = mesh.uvs if mesh.uvs is not None else np.zeros((len(mesh.vertices), 2), np.float32)
        alphas = mesh.colors[:, 3] if mesh.colors is not None else np.ones(len(mesh.vertices), np.float32)
        records = np.zeros(len(mesh.faces), np.float32)
        triangle_blocks, material_rows = [], []
        for number, k in enumerate(cut_out):
            material = geometry.materials[k]
            assert isinstance(material, Pbr)
            faces = mesh.faces[geometry.object_faces[k]]
            block = np.zeros((len(faces), ALPHA_TRIANGLE_RECORD, 4), np.float32)
            corner_uvs = uvs[faces]  # (T, 3, 2)
            block[:, 0] = corner_uvs[:, :2].reshape(-1, 4)
            block[:, 1, :2] = corner_uvs[:, 2]
            block[:, 1, 2] = number
            block[:, 2, :3] = alphas[faces] if geometry.vertex_colored[k] else 1.0
            first = sum(len(b) for b in triangle_blocks)
            records[geometry.object_faces[k]] = np.arange(first, first + len(faces)) + 1
            triangle_blocks.append(block)
            material_rows.append(_material_record(material, places.get(id(material.base_color_texture))))
        return CoverageTables(records, np.concatenate(triangle_blocks), np.stack(material_rows), atlas)

    def upload(self, ctx: moderngl.Context) -> "CoverageBuffers":
        atlas = ctx.texture((self.atlas.shape[1], self.atlas.shape[0]), 1, np.ascontiguousarray(self.atlas).tobytes(),
                            dtype="f1")
        atlas.filter = (moderngl.NEAREST, moderngl.NEAREST)
        return CoverageBuffers(ctx.buffer(self.triangles.tobytes()), ctx.buffer(self.materials.tobytes()), atlas)


@dataclass(frozen=True, eq=False)
class CoverageBuffers:
    """The tables on one GL context, bound at fixed bindings and units."""

    triangles: moderngl.Buffer
    materials: moderngl.Buffer
    atlas: moderngl.Texture

    def bind(self) -> None:
        self.triangles.bind_to_storage_buffer(BINDING_ALPHA_TRIANGLES)
        self.materials.bind_to_storage_buffer(BINDING_ALPHA_MATERIALS)
        self.atlas.use(UNIT_ALPHA_ATLAS)

    def release(self) -> None:
        for obj in (self.triangles, self.materials, self.atlas):
            obj.release()


def _material_record(material: Pbr, place: tuple[int, int, int, int] | None) -> np.ndarray:
    record = np.zeros((ALPHA_MATERIAL_RECORD, 4), np.float32)
    record[0] = (ALPHA_MODES.index(material.alpha_mode), material.alpha_cutoff, material.base_alpha, place is not None)
    texture = material.base_color_texture
    if place is not None and texture is not None:
        record[1] = place
        record[2, :2] = [WRAP_CODES[mode] for mode in texture.wrap]
        record[3:5, :3] = texture.uv_matrix()[:2]
    else:
        record[3:5, :3] = np.eye(3)[:2]
    return record


def pack_alpha_atlas(textures: list[Texture], max_side: int) -> tuple[np.ndarray, dict[int, tuple[int, int, int, int]]]:
    """The textures' alpha channels (8 bits) in shelves of one image, tallest first, and each
    texture's place (x, y, width, height) in it by id; a 1x1 image where there are none."""
    if not textures:
        return np.zeros((1, 1), np.uint8), {}
    sizes = [t.pixels.shape[:2] for t in textures]
    width = min(max_side, max(max(w for _, w in sizes), int(np.ceil(np.sqrt(sum(h * w for h, w in sizes))))))
    places: dict[int, tuple[int, int, int, int]] = {}
    x = y = shelf = 0
    for index in sorted(range(len(textures)), key=lambda i: -sizes[i][0]):
        h, w = sizes[index]
        if w > max_side:
            raise FsglError(f"an alpha texture {w} texels wide is wider than this OpenGL driver's {max_side}")
        if x + w > width:
            x, y, shelf = 0, y + shelf, 0
        places[id(textures[index])] = (x, y, w, h)
        x, shelf = x + w, max(shelf, h)
    height = y + shelf
    if height > max_side:
        raise FsglError(f"the cut-out materials' alpha textures need a {width}x{height} atlas, more than this "
                        f"OpenGL driver's {max_side} a side; use smaller textures")
    atlas = np.zeros((height, width), np.uint8)
    for texture in textures:
        px, py, w, h = places[id(texture)]
        atlas[py:py + h, px:px + w] = texture.rgba8()[..., 3]
    return atlas, places
