"""G-buffer pass: world position, shading normal (+ view depth), the material's colour, geometric
normal (+ object index), material parameters, emission; one draw per object.

The targets, their locations and channels: fsgl/passes/gbuffer_layout.py."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Collection

import moderngl
import numpy as np

from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.mesh import vertex_tangents, vertex_uvs
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_FACE_NORMALS, BINDING_FACE_OFFSETS
from fsgl.gl.texel_textures import texel_size, texel_texture
from fsgl.gl.uniforms import set_uniform
from fsgl.materials import TEXTURE_SLOT_DEFINES, is_cut_out
from fsgl.passes.camera_uniforms import set_camera_uniforms
from fsgl.passes.gbuffer_layout import CHANNELS, TARGETS
from fsgl.passes.gbuffer_materials import MaterialDraws
from fsgl.passes.uv_islands import filled_textures
from fsgl.scene import Camera
from fsgl.shared_constants import GOLDEN_RATIO_32

# A vec4 per triangle, read by gl_PrimitiveID (glsl/gbuffer/gbuffer.frag): xyz its geometric
# normal, w its object's index (exact in float32 below 2^24 objects), which the fragment
# shader writes to the geometric target's w for the `object` AOV (fsgl/aovs.py).
FACE_NORMAL_BYTES = 16


@dataclass
class GBuffer:
    """The targets of one G-buffer pass: the image's W x H texels of textures that may be a
    texel larger (fsgl.gl.texel_textures)."""

    textures: dict[str, moderngl.Texture]
    depth: moderngl.Texture
    framebuffer: moderngl.Framebuffer
    size: tuple[int, int]  # (W, H) of the image

    def read(self, name: str) -> np.ndarray:
        """(H, W, 4) float32 of one target, row 0 at the image top."""
        texture = self.textures[name]
        (w, h), (tw, th) = self.size, texture.size
        data = np.frombuffer(texture.read(), dtype=np.float32).reshape(th, tw, CHANNELS)
        return data[h - 1::-1, :w].copy()

    def release(self) -> None:
        for obj in (*self.textures.values(), self.depth, self.framebuffer):
            obj.release()


def near_far(camera: Camera, bounds: np.ndarray) -> tuple[float, float]:
    """Clip planes that enclose the scene's bounding box as seen from the eye."""
    corners = np.array([[bounds[i][0], bounds[j][1], bounds[k][2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    eye = np.asarray(camera.eye, dtype=np.float64)
    far = float(np.linalg.norm(corners - eye, axis=1).max()) * 1.01 + 1e-3
    # A near plane as far out as the box allows keeps the 24-bit depth test precise.
    outside = float(np.linalg.norm(eye - np.clip(eye, bounds[0], bounds[1])))
    return max(0.5 * outside, far * 1e-5), far


def check_face_count(ctx: moderngl.Context, count: int) -> None:
    """Refuse a scene whose face normals exceed one storage block of the driver (llvmpipe:
    128 MiB, 8.4M triangles), which gbuffer.frag reads them from."""
    limit = int(ctx.info.get("GL_MAX_SHADER_STORAGE_BLOCK_SIZE") or 0)
    if limit and count * FACE_NORMAL_BYTES > limit:
        raise FsglError(f"the scene has {count} triangles; this OpenGL driver's storage blocks hold the "
                        f"face normals of at most {limit // FACE_NORMAL_BYTES}; use fewer triangles")


def coverage_seed(jitter: tuple[float, float]) -> int:
    """The "blend" decisions' seed of a G-buffer pass at sub-pixel ``jitter``: the same
    position decides the same (the G-buffer cache keeps passes by it), another anew."""
    bits = np.array(jitter, np.float32).view(np.uint32).astype(np.uint64)
    return int((bits[0] * GOLDEN_RATIO_32 + bits[1]) & 0xFFFFFFFF)


class GBufferPass:
    def __init__(self, ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry) -> None:
        check_face_count(ctx, len(geometry.face_normals))
        self.ctx = ctx
        self.geometry = geometry
        # ALPHA_MATERIALS 0 compiles no coverage test (glsl/gbuffer/coverage.glsl): an opaque
        # scene's fragments are never discarded and keep the early depth test.
        self.cut_out = any(is_cut_out(material) for material in geometry.materials)
        self._buffers: list[moderngl.Buffer] = []
        self.materials = MaterialDraws(ctx, geometry.materials, filled_textures(ctx, loader, geometry))
        self.materials.upload_all()
        # One program variant per set of textures that objects read (MATERIAL_TEXTURES,
        # glsl/gbuffer/material.glsl): an untextured object's fragments look nothing up
        # (the default scene's G-buffer pass in 0.62x the time).
        self.variants: list[int] = []  # per object: its program's MATERIAL_TEXTURES
        self.vaos: dict[int, moderngl.VertexArray] = {}
        if not geometry.is_empty:
            mesh = geometry.mesh
            tangents = vertex_tangents(mesh)
            colors = mesh.colors if mesh.colors is not None else np.ones((len(mesh.vertices), 4), np.float32)
            vertices = np.hstack([mesh.vertices, mesh.normals, vertex_uvs(mesh), vertex_uvs(mesh, 1), tangents, colors])
            vbo = ctx.buffer(vertices.astype(np.float32).tobytes())
            ibo = ctx.buffer(mesh.faces.astype(np.uint32).tobytes())
            normals = np.zeros((len(geometry.face_normals), 4), np.float32)
            normals[:, :3] = geometry.face_normals
            normals[:, 3] = geometry.face_objects
            self.face_normals = ctx.buffer(normals.tobytes())
            self.face_offsets = ctx.buffer(geometry.face_shadow_offsets.tobytes())
            self._buffers = [vbo, ibo, self.face_normals, self.face_offsets]
            has_tangents = [bool(np.any(tangents[mesh.faces[faces].ravel(), 3] != 0)) for faces in geometry.object_faces]
            self.variants = [self.materials.slots_read(index, has) for index, has in enumerate(has_tangents)]
            for variant in dict.fromkeys(self.variants):
                program = loader.program("gbuffer/gbuffer.vert", "gbuffer/gbuffer.frag",
                                         {**TEXTURE_SLOT_DEFINES, "ALPHA_MATERIALS": int(self.cut_out),
                                          "MATERIAL_TEXTURES": variant})
                # skip_errors: a variant that reads no texture has no uv or tangent inputs.
                self.vaos[variant] = ctx.vertex_array(
                    program, [(vbo, "3f 3f 2f 2f 4f 4f", "in_position", "in_normal", "in_uv", "in_uv1", "in_tangent",
                               "in_color")], index_buffer=ibo, skip_errors=True)

    def render(self, camera: Camera, jitter: tuple[float, float] = (0.0, 0.0),
               objects: Collection[int] | None = None, footprint_scale: float = 1.0) -> GBuffer:
        """The G-buffer of ``camera`` with its pixels' sample points moved by ``jitter``;
        ``objects``: the indices of the scene objects drawn (default: all), the rest left out;
        ``footprint_scale``: the share of the pixel each texture lookup filters
        (PassPlan.footprint_scale)."""
        size = (camera.width, camera.height)
        textures = {name: texel_texture(self.ctx, *size, CHANNELS, "f4") for name in TARGETS}
        for texture in textures.values():
            texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        depth = self.ctx.depth_texture(texel_size(*size))
        framebuffer = self.ctx.framebuffer([textures[n] for n in TARGETS], depth)
        framebuffer.viewport = (0, 0, *size)
        framebuffer.use()
        # The image's texels only: the spare row and column are never read, and clearing
        # them can cost a row and a column of llvmpipe's 64x64 tiles (512 -> 513).
        framebuffer.clear(0.0, 0.0, 0.0, 0.0, depth=1.0, viewport=(0, 0, *size))
        if self.vaos:
            near, far = near_far(camera, self.geometry.bounds)
            view = camera.view_matrix()
            view_projection = camera.projection_matrix(near, far, jitter) @ view
            for vao in self.vaos.values():
                program = vao.program
                program["view_projection"].write(view_projection.T.astype("f4").tobytes())
                program["view"].write(view.T.astype("f4").tobytes())
                set_camera_uniforms(program, camera)
                # Absent from a variant that reads no texture (its lookups are the footprint's use).
                set_uniform(program, "footprint_scale", float(footprint_scale), optional=True)
                if self.cut_out:
                    set_uniform(program, "coverage_seed", coverage_seed(jitter))
            self.face_normals.bind_to_storage_buffer(BINDING_FACE_NORMALS)
            self.face_offsets.bind_to_storage_buffer(BINDING_FACE_OFFSETS)
            # Every pass sets all of its state: a context shared with other code (pyrender,
            # a window's overlay) may come with blending or culling on.
            for index, faces in enumerate(self.geometry.object_faces):
                if objects is not None and index not in objects:
                    continue
                # Surfaces are two-sided unless their object says not (glTF's doubleSided: false).
                culled = not self.geometry.double_sided[index]
                self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE if culled else moderngl.DEPTH_TEST)
                if culled:
                    self.ctx.front_face, self.ctx.cull_face = "ccw", "back"
                vao = self.vaos[self.variants[index]]
                self.materials.bind(vao.program, index, self.variants[index])
                # Colours of 1 interpolate to 1 +- an ulp: an uncoloured object is not tinted at all.
                set_uniform(vao.program, "vertex_colored", self.geometry.vertex_colored[index])
                set_uniform(vao.program, "primitive_base", faces.start)
                vao.render(moderngl.TRIANGLES, vertices=3 * (faces.stop - faces.start), first=3 * faces.start)
            self.ctx.enable_only(moderngl.NOTHING)
        return GBuffer(textures, depth, framebuffer, size)

    def release(self) -> None:
        self.materials.release()
        for obj in (*self._buffers, *self.vaos.values()):  # the programs are the context's (fsgl.gl.shaders)
            obj.release()
