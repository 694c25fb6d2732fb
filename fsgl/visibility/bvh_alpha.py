"""Cut-out surfaces for `exact` shadow rays: what glsl/visibility/bvh.glsl reads to test a
hit's coverage, any-hit style (fsgl.materials.Pbr's alpha_mode "mask" and "blend").

A hit on a triangle of a cut-out material counts where its coverage a (base_alpha × the
base colour texture's alpha × the vertex alpha, at the hit's texture coordinates) is at
least the cutoff ("mask"), or with probability a ("blend": the ray goes on through the
surface otherwise, so that a pixel's shadow rays average to the transmitted fraction).
The G-buffer's test is glsl/gbuffer/coverage.glsl; both read the same texture alpha
(here bilinear at the base level, there trilinear).

Layout (storage buffers of vec4, fsgl/gl/bindings.py; ``CoverageTables``, uploaded as
fsgl.texture_atlas.AtlasBuffers):

- a stored BVH triangle's word 1 .w (fsgl/visibility/bvh.py) holds 1 + its record's index
  in ``triangles``, 0 for an opaque triangle: ``ALPHA_TRIANGLE_RECORD`` vec4s a record,
  [u0, v0, u1, v1], [u2, v2, material, 0], [a0, a1, a2, 0] (texture coordinates, in the set
  the coverage texture reads, and vertex alphas of its corners, ``material`` an index into ``materials``);
- ``materials``: ``ALPHA_MATERIAL_RECORD`` vec4s each, [mode, cutoff, base_alpha, has alpha
  texture], [atlas x, y, width, height], [wrap s, wrap t, 0, 0] (WRAP_CODES), then the two
  rows of the texture transform (Texture.uv_matrix);
- ``atlas``: the alpha channels of the cut-out materials' base colour textures packed into
  one R8 texture (fsgl/texture_atlas.py, read by glsl/common/atlas.glsl).
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.geometry import SceneGeometry
from fsgl.gl.bindings import BINDING_ALPHA_MATERIALS, BINDING_ALPHA_TRIANGLES, UNIT_ALPHA_ATLAS
from fsgl.materials import ALPHA_MODES, Pbr, SpecularGlossiness, Texture, Unlit, coverage_texture, cut_out_texture, is_cut_out
from fsgl.materials.material import PBR_LIKE
from fsgl.mesh import vertex_alphas
from fsgl.texture_atlas import AtlasBuffers, Place, pack_atlas, sampler_rows

ALPHA_TRIANGLE_RECORD = 3
ALPHA_MATERIAL_RECORD = 5


@dataclass(frozen=True, eq=False)
class CoverageTables:
    """The host side: each original triangle's record number + 1 (0: opaque), the two record
    arrays, and the atlas (fsgl.texture_atlas) of the alpha channels, 8 bits."""

    triangle_records: np.ndarray   # (F,) float32
    object_materials: tuple[int, ...]  # each scene object's record in ``materials``, -1 opaque
    triangles: np.ndarray          # (T, ALPHA_TRIANGLE_RECORD, 4) float32
    materials: np.ndarray          # (M, ALPHA_MATERIAL_RECORD, 4) float32
    atlas: np.ndarray              # (H, W, 1) uint8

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
            texture = coverage_texture(geometry.materials[k])  # type: ignore[arg-type]
            if texture is not None and texture.has_alpha:  # RGB: alpha 1 throughout
                textures.setdefault(id(texture), texture)
        atlas, place_list = pack_atlas([t.rgba8()[..., 3:] for t in textures.values()], max_side,
                                       "the cut-out materials' alpha")
        places = dict(zip(textures, place_list))
        uvs = geometry.texture_uvs(cut_out_texture)
        alphas = vertex_alphas(mesh)
        records = np.zeros(len(mesh.faces), np.float32)
        triangle_blocks, material_rows = [], []
        for number, k in enumerate(cut_out):
            material = geometry.materials[k]
            assert isinstance(material, (*PBR_LIKE, Unlit))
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
            material_rows.append(_material_record(material, places.get(id(coverage_texture(material)))))
        object_materials = tuple(cut_out.index(k) if k in cut_out else -1 for k in range(len(geometry.materials)))
        return CoverageTables(records, object_materials, np.concatenate(triangle_blocks), np.stack(material_rows), atlas)

    @staticmethod
    def for_context(ctx: moderngl.Context, geometry: SceneGeometry) -> "CoverageTables | None":
        """``of`` with the atlas side the context's driver allows (GL_MAX_TEXTURE_SIZE)."""
        return CoverageTables.of(geometry, int(ctx.info.get("GL_MAX_TEXTURE_SIZE") or 16384))

    def upload(self, ctx: moderngl.Context) -> AtlasBuffers:
        return AtlasBuffers.upload(ctx, self.triangles, self.materials, self.atlas,
                                   (BINDING_ALPHA_TRIANGLES, BINDING_ALPHA_MATERIALS, UNIT_ALPHA_ATLAS))


def _material_record(material: Pbr | SpecularGlossiness | Unlit, place: Place | None) -> np.ndarray:
    record = np.zeros((ALPHA_MATERIAL_RECORD, 4), np.float32)
    record[0] = (ALPHA_MODES.index(material.alpha_mode), material.alpha_cutoff, material.base_alpha, place is not None)
    record[1:] = sampler_rows(coverage_texture(material), place)
    return record
