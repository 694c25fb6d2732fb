"""The UV islands of a scene's textures, rasterised on the GPU, and the textures with their
gutters filled from them (fsgl.materials.gutters) before the G-buffer uploads them.

Each triangle of each object that samples a texture is drawn into a one-channel target of
the texture's size as its bounding box grown by a texel, where glsl/gutters/island.frag
keeps the texels whose one-texel square meets the triangle: exactly the texels a bilinear
lookup inside the triangle can read (fsgl.materials.gutters.island_mask is its twin).
"""

from __future__ import annotations

import hashlib

import moderngl
import numpy as np

from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader
from fsgl.gl.uniforms import set_uniform
from fsgl.materials import Texture
from fsgl.materials.gutters import MAX_FILLED_TEXELS, GutterFill, wrapped_triangles
from fsgl.mesh import texture_uvs


def filled_textures(ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry) -> dict[int, Texture]:
    """Per texture of the scene (by id) that has gutters, its copy with them filled; a texture
    that tiles, or whose every texel a lookup can read, is left out (uploaded as it is)."""
    mesh = geometry.mesh
    if not mesh.uv_sets:  # no object has texture coordinates, so none keeps a texture
        return {}
    uses: dict[int, tuple[Texture, list[np.ndarray]]] = {}
    for material, faces in zip(geometry.materials, geometry.object_faces):
        for texture in {id(t): t for t in material.gpu_textures().values()}.values():
            uvs = texture_uvs(mesh, texture)[mesh.faces[faces]].astype(np.float64)  # (N, 3, 2), its set's
            matrix = texture.uv_matrix()
            uses.setdefault(id(texture), (texture, []))[1].append(uvs @ matrix[:2, :2].T + matrix[:2, 2])
    filled = {}
    fills: dict[tuple, GutterFill | None] = {}  # textures of one layout (a model's maps) share theirs
    for key, (texture, parts) in uses.items():
        height, width = texture.pixels.shape[:2]
        triangles = wrapped_triangles(np.concatenate(parts), texture.wrap)
        if triangles is None or width * height > MAX_FILLED_TEXELS or width * height == 1:
            continue
        layout = (width, height, hashlib.sha1(np.ascontiguousarray(triangles).tobytes()).hexdigest())
        if layout not in fills:
            fills[layout] = GutterFill.of(island_texels(ctx, loader, (width, height), triangles))
        if fills[layout] is not None:
            filled[key] = Texture(fills[layout].apply(texture.pixels), texture.source, texture.wrap, texture.transform)
    return filled


def island_texels(ctx: moderngl.Context, loader: ShaderLoader, size: tuple[int, int],
                  triangles: np.ndarray) -> np.ndarray:
    """(H, W) bool, row 0 the image's top: the texels of a (W, H) texture that a bilinear
    lookup inside one of ``triangles`` (N, 3, 2, texture coordinates) can read."""
    program = loader.program("gutters/island.vert", "gutters/island.frag")
    target = ctx.texture(size, 1, dtype="f1")
    framebuffer = ctx.framebuffer([target])
    corners = ctx.buffer(np.ascontiguousarray(triangles, np.float32).tobytes())
    vao = ctx.vertex_array(program, [(corners, "2f 2f 2f /i", "in_a", "in_b", "in_c")])
    try:
        framebuffer.use()
        framebuffer.viewport = (0, 0, *size)
        framebuffer.clear(0.0, 0.0, 0.0, 0.0)
        ctx.enable_only(moderngl.NOTHING)
        set_uniform(program, "texture_size", tuple(float(s) for s in size))
        vao.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=len(triangles))
        # The target's row 0 is v = 0 (island.vert maps v to y unflipped): the image's top.
        texels = np.frombuffer(framebuffer.read(components=1, dtype="f1"), np.uint8)
        return texels.reshape(size[1], size[0]) > 0
    finally:
        for obj in (vao, corners, framebuffer, target):
            obj.release()
