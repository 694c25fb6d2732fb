"""Emissive surfaces as lights: the tables glsl/lighting/emitters.glsl samples them from.

A pbr surface that emits (``emissive`` × its texture: what the camera sees of it) lights the
other surfaces. Each pixel takes ``emitter_samples`` points on the emissive triangles, a
triangle chosen with probability proportional to its area × the luminance of its emission
(the factor × the texture's mean over the triangle, estimated, plus a floor so that no
triangle that may emit has probability 0) and a point uniformly on it; each adds

    Le(y) · f(ωo, ω) · max(0, n·ω) · |n_y·ω| / (d² · p(y)) · v(x, y) / N,

p(y) = P(triangle) / its area the density in area, so that the sum is unbiased for the
emitted light whatever the sampler of the environment (docs/conventions.md 6). A
two-sided object emits from both sides, a single-sided one (glTF's doubleSided: false)
from its front, as the camera sees it. The environment's shadow rays are blocked by
emissive surfaces as by any other: the two lights never count twice. An unlit surface
(KHR_materials_unlit: shown as it is, not lit) lights nothing, as Blender's glTF importer
makes it (its emission is seen by camera rays only).

Layout (storage buffers of vec4, fsgl/gl/bindings.py):

- ``triangles``: EMITTER_TRIANGLE_RECORD vec4s each, [v0, cdf], [v1 - v0, area],
  [v2 - v0, material], [uv0, uv1], [uv2, front only, 0], [a0, a1, a2, 0], [cuv0, cuv1],
  [cuv2, 0, 0]: the world-space corners, the cumulative probability up to and including
  this triangle, its texture coordinates in the set the emission texture reads, its
  corners' vertex alphas (1 without vertex colours), and the coordinates in the set the
  coverage texture reads (Texture.uv_set; the two differ only where the file says so);
- ``materials``: EMITTER_MATERIAL_RECORD vec4s each, [emission factor, has a texture],
  [atlas place], [wrap s, wrap t, 0, 0], the two rows of the texture transform; then
  [alpha mode, cutoff, base alpha, has a coverage texture] and that texture's four rows
  (a cut-out surface emits where it covers, as the camera sees it: base alpha × texture
  alpha × vertex alpha, the G-buffer's and the shadow rays' coverage);
- ``atlas``: the emission textures (and the cut-out ones' coverage textures, their alpha),
  linear float32 (fsgl/texture_atlas.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.envmap import luminance
from fsgl.geometry import SceneGeometry
from fsgl.gl.bindings import BINDING_EMITTER_MATERIALS, BINDING_EMITTER_TRIANGLES, UNIT_EMITTER_ATLAS
from fsgl.materials import ALPHA_MODES, Material, Pbr, SpecularGlossiness, Texture, cut_out_texture, lights_others
from fsgl.materials.material import PBR_LIKE
from fsgl.mesh import vertex_alphas
from fsgl.texture_atlas import AtlasBuffers, Place, pack_atlas, sampler_rows

EMITTER_TRIANGLE_RECORD = 8
EMITTER_MATERIAL_RECORD = 10
EMITTER_SAMPLE_SHARE = 4  # a pass's emitter samples: ceil(M / this), at least 1
WEIGHT_IMAGE_SIDE = 64     # a texture's mean over a triangle is read from one this small
WEIGHT_FLOOR = 0.05        # of the texture's mean: the least weight of a textured triangle
# The atlas holds each texture at most this many texels a side (block means): float32 RGBA,
# 16 MiB each, where an 8k emission map at full size would take 1 GiB. The light it sheds
# is then that of a texture blurred to this size; the camera sees the texture itself.
ATLAS_TEXTURE_SIDE = 1024


def emitter_samples(spp: int) -> int:
    """The emitter samples a pixel takes in a pass of M = ``spp`` environment samples."""
    return max(1, -(-spp // EMITTER_SAMPLE_SHARE))


@dataclass(frozen=True, eq=False)
class EmitterTables:
    """The host side of the layout in the module docstring."""

    triangles: np.ndarray  # (T, EMITTER_TRIANGLE_RECORD, 4) float32
    materials: np.ndarray  # (M, EMITTER_MATERIAL_RECORD, 4) float32
    atlas: np.ndarray      # (H, W, 4) float32 linear emission

    @staticmethod
    def of(geometry: SceneGeometry, max_side: int) -> "EmitterTables | None":
        """The tables of the scene's emissive surfaces, None where none emits."""
        emitting = [k for k, material in enumerate(geometry.materials) if lights_others(material)]
        if not emitting:  # SceneGeometry.emissive is False
            return None
        mesh = geometry.mesh
        textures: dict[int, Texture] = {}  # emission textures and cut-out ones' coverage textures
        for k in emitting:
            material = geometry.materials[k]
            for texture in (material.gpu_textures().get("emission"),
                            cut_out_texture(material)):
                if texture is not None:
                    textures.setdefault(id(texture), texture)
        linear = {key: t.linear(srgb=True).astype(np.float32) for key, t in textures.items()}  # decoded once
        atlas, place_list = pack_atlas([reduced(image) for image in linear.values()], max_side,
                                       "the emissive surfaces' textures")
        places = dict(zip(textures, place_list))
        uvs = geometry.texture_uvs(emissive_texture)  # each object's in the set its textures read
        coverage_uvs = geometry.texture_uvs(cut_out_texture)
        alphas = vertex_alphas(mesh)
        blocks, weights, material_rows = [], [], []
        for number, k in enumerate(emitting):
            material = geometry.materials[k]
            assert isinstance(material, PBR_LIKE)  # lights_others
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
            block[:, 5, :3] = alphas[faces]
            block[:, 6] = coverage_uvs[faces][:, :2].reshape(-1, 4)
            block[:, 7, :2] = coverage_uvs[faces][:, 2]
            blocks.append(block)
            texture = material.emissive_texture
            brightness = 1.0 if texture is None else texture_brightness(texture, linear[id(texture)], uvs[faces])
            weights.append(area * float(luminance(np.asarray(material.emissive))) * brightness)
            material_rows.append(_material_record(material, places))
        triangles = np.concatenate(blocks)
        weight = np.concatenate(weights)
        power = float(weight.sum())
        if not power > 0.0:
            return None  # degenerate triangles only: nothing has area to emit from
        cdf = np.cumsum(weight) / power
        cdf[-1] = 1.0
        triangles[:, 0, 3] = cdf
        return EmitterTables(triangles, np.stack(material_rows), atlas.astype(np.float32))

    def upload(self, ctx: moderngl.Context) -> AtlasBuffers:
        return AtlasBuffers.upload(ctx, self.triangles, self.materials, self.atlas,
                                   (BINDING_EMITTER_TRIANGLES, BINDING_EMITTER_MATERIALS, UNIT_EMITTER_ATLAS))


def emissive_texture(material: Material) -> Texture | None:
    return material.emissive_texture if isinstance(material, PBR_LIKE) else None


def _material_record(material: Pbr | SpecularGlossiness, places: dict[int, Place]) -> np.ndarray:
    """[emission factor, has a texture], its sampler rows; then [alpha mode, cutoff, base
    alpha, has a coverage texture] and the coverage texture's sampler rows (a cut-out
    surface emits where it covers: "mask" at coverage >= cutoff, "blend" x coverage)."""
    record = np.zeros((EMITTER_MATERIAL_RECORD, 4), np.float32)
    texture = material.emissive_texture
    record[0] = (*material.emissive, texture is not None)
    record[1:5] = sampler_rows(texture, places.get(id(texture)))
    coverage = cut_out_texture(material)
    if coverage is not None and not coverage.has_alpha:
        coverage = None  # base_alpha alone
    record[5] = (ALPHA_MODES.index(material.alpha_mode), material.alpha_cutoff, material.base_alpha,
                 coverage is not None)
    record[6:10] = sampler_rows(coverage, places.get(id(coverage)))
    return record


def texture_brightness(texture: Texture, linear: np.ndarray, corner_uvs: np.ndarray) -> np.ndarray:
    """(T,) the luminance of ``texture`` (its decoded texels ``linear``) over each triangle
    (corner texture coordinates (T, 3, 2)), estimated at its corners and centroid on the
    texture's block means at most WEIGHT_IMAGE_SIDE a side, and floored at WEIGHT_FLOOR ×
    the texture's mean: a triangle's sampling weight, so that the samples go where the
    emission is without leaving any out."""
    image = luminance(linear[..., :3]).astype(np.float64)
    small = reduced(image[..., None], WEIGHT_IMAGE_SIDE)[..., 0]
    points = np.concatenate([corner_uvs, corner_uvs.mean(axis=1, keepdims=True)], axis=1)  # (T, 4, 2)
    st = points @ texture.uv_matrix()[:2, :2].T + texture.uv_matrix()[:2, 2]
    for axis, mode in enumerate(texture.wrap):
        if mode == "repeat":
            st[..., axis] = np.mod(st[..., axis], 1.0)
        elif mode == "mirrored_repeat":
            st[..., axis] = 1.0 - np.abs(np.mod(st[..., axis], 2.0) - 1.0)
    column = np.clip((st[..., 0] * small.shape[1]).astype(np.int64), 0, small.shape[1] - 1)
    row = np.clip((st[..., 1] * small.shape[0]).astype(np.int64), 0, small.shape[0] - 1)
    return small[row, column].mean(axis=1) + WEIGHT_FLOOR * max(float(image.mean()), 1e-6)


def reduced(image: np.ndarray, side: int = ATLAS_TEXTURE_SIDE) -> np.ndarray:
    """``image`` (H, W, C) as the means of k x k blocks, k the least whole factor that
    brings both sides to at most ``side`` (the image itself where it is that small)."""
    k = -(-max(image.shape[:2]) // side)
    if k <= 1:
        return image
    h, w = image.shape[0] // k * k, image.shape[1] // k * k  # a ragged edge of under k texels is left out
    return image[:h, :w].reshape(h // k, k, w // k, k, -1).mean(axis=(1, 3)).astype(image.dtype)
