"""Emissive surfaces as lights: the tables glsl/lighting/emitters.glsl samples them from.

A surface that emits (a pbr's ``emissive`` × its texture, an unlit's colour × its texture
and vertex colours: exactly what the camera sees of it) lights the other surfaces. Each
pixel takes ``emitter_samples`` points on the emissive triangles, a triangle chosen with
probability proportional to its area × the luminance of its material's emission factor
and a point uniformly on it; each adds

    Le(y) · f(ωo, ω) · max(0, n·ω) · |n_y·ω| / (d² · p(y)) · v(x, y) / N,

p(y) = P(triangle) / its area the density in area, so that the sum is unbiased for the
emitted light whatever the sampler of the environment (docs/conventions.md 6). A
two-sided object emits from both sides, a single-sided one (glTF's doubleSided: false)
from its front, as the camera sees it. The environment's shadow rays are blocked by
emissive surfaces as by any other: the two lights never count twice.

Layout (storage buffers of vec4, fsgl/gl/bindings.py):

- ``triangles``: EMITTER_TRIANGLE_RECORD vec4s each, [v0, cdf], [v1 - v0, area],
  [v2 - v0, material], [uv0, uv1], [uv2, front only, 0], [c0, 0], [c1, 0], [c2, 0]: the
  world-space corners, the cumulative probability up to and including this triangle, its
  texture coordinates and (unlit) vertex colours;
- ``materials``: EMITTER_MATERIAL_RECORD vec4s each, [emission factor, has a texture],
  [atlas place], [wrap s, wrap t, 0, 0], then the two rows of the texture transform;
- ``atlas``: the emission textures, linear RGBA16F or 32F (fsgl/texture_atlas.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.envmap import luminance
from fsgl.geometry import SceneGeometry
from fsgl.gl.bindings import BINDING_EMITTER_MATERIALS, BINDING_EMITTER_TRIANGLES, UNIT_EMITTER_ATLAS
from fsgl.materials import Texture, Unlit
from fsgl.texture_atlas import AtlasBuffers, Place, pack_atlas, sampler_rows

EMITTER_TRIANGLE_RECORD = 8
EMITTER_MATERIAL_RECORD = 5
EMITTER_SAMPLE_SHARE = 4  # a pass's emitter samples: ceil(M / this), at least 1


def emitter_samples(spp: int) -> int:
    """The emitter samples a pixel takes in a pass of M = ``spp`` environment samples."""
    return max(1, -(-spp // EMITTER_SAMPLE_SHARE))


@dataclass(frozen=True, eq=False)
class EmitterTables:
    """The host side of the layout in the module docstring."""

    triangles: np.ndarray  # (T, EMITTER_TRIANGLE_RECORD, 4) float32
    materials: np.ndarray  # (M, EMITTER_MATERIAL_RECORD, 4) float32
    atlas: np.ndarray      # (H, W, 4) float32 linear emission
    power: float           # the sum of area × luminance of the factor: 0 for no emitter

    @staticmethod
    def of(geometry: SceneGeometry, max_side: int) -> "EmitterTables | None":
        """The tables of the scene's emissive surfaces, None where none emits."""
        emitting = [k for k, material in enumerate(geometry.materials) if max(material.gpu().emission) > 0.0]
        if not emitting:  # SceneGeometry.emissive is False
            return None
        mesh = geometry.mesh
        textures: dict[int, Texture] = {}
        for k in emitting:
            texture = geometry.materials[k].gpu_textures().get("emission")
            if texture is not None:
                textures.setdefault(id(texture), texture)
        atlas, place_list = pack_atlas([t.linear(srgb=True).astype(np.float32) for t in textures.values()],
                                       max_side, "the emissive surfaces' textures")
        places = dict(zip(textures, place_list))
        uvs = mesh.uvs if mesh.uvs is not None else np.zeros((len(mesh.vertices), 2), np.float32)
        blocks, weights, material_rows = [], [], []
        for number, k in enumerate(emitting):
            material = geometry.materials[k]
            faces = mesh.faces[geometry.object_faces[k]]
            corners = mesh.vertices[faces].astype(np.float64)  # (T, 3, 3)
            e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
            area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
            block = np.zeros((len(faces), EMITTER_TRIANGLE_RECORD, 4), np.float32)
            block[:, 0, :3], block[:, 1, :3], block[:, 2, :3] = corners[:, 0], e1, e2
            block[:, 1, 3], block[:, 2, 3] = area, number
            block[:, 3] = uvs[faces][:, :2].reshape(-1, 4)
            block[:, 4, :2] = uvs[faces][:, 2]
            block[:, 4, 2] = not geometry.double_sided[k]
            tinted = isinstance(material, Unlit) and geometry.vertex_colored[k] and mesh.colors is not None
            block[:, 5:8, :3] = mesh.colors[faces][..., :3] if tinted else 1.0  # type: ignore[index]
            blocks.append(block)
            weights.append(area * float(luminance(np.asarray(material.gpu().emission))))
            texture = material.gpu_textures().get("emission")
            material_rows.append(_material_record(material.gpu().emission, texture, places.get(id(texture))))
        triangles = np.concatenate(blocks)
        weight = np.concatenate(weights)
        power = float(weight.sum())
        if not power > 0.0:
            return None  # degenerate triangles only: nothing has area to emit from
        cdf = np.cumsum(weight) / power
        cdf[-1] = 1.0
        triangles[:, 0, 3] = cdf
        return EmitterTables(triangles, np.stack(material_rows), atlas.astype(np.float32), power)

    def upload(self, ctx: moderngl.Context) -> AtlasBuffers:
        return AtlasBuffers.upload(ctx, self.triangles, self.materials, self.atlas,
                                   (BINDING_EMITTER_TRIANGLES, BINDING_EMITTER_MATERIALS, UNIT_EMITTER_ATLAS))


def _material_record(emission: tuple[float, float, float], texture: Texture | None, place: Place | None) -> np.ndarray:
    record = np.zeros((EMITTER_MATERIAL_RECORD, 4), np.float32)
    record[0] = (*emission, texture is not None)
    record[1:] = sampler_rows(texture, place)
    return record
