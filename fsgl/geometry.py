"""The whole scene flattened into world-space arrays for the GPU passes."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np

from fsgl.materials import Material, Texture, lights_others
from fsgl.materials.material import DIFFUSE
from fsgl.mesh import Mesh, concatenate, texture_uvs, vertex_uvs
from fsgl.scene import Scene

# `exact` shadow rays start this many float32 ulps of their triangle's largest |coordinate| off
# it, along its normal: the rasteriser's interpolated positions lie within ~6 ulps of the
# triangle's plane (tilted quads of sizes 1 to 200, llvmpipe), Möller–Trumbore's distance to
# its own triangle errs by as many; the rest is margin for other drivers. An offset relative
# to the scene instead (1e-4 of its diagonal until December 2026) moved every shadow edge by
# a share of the ground's size: on a silver sphere beside a 48-unit ground, 0.2 pixel, and
# the sun's highlight came out 0.94% brighter than Mitsuba's (tests/test_shadow_offset.py).
SHADOW_OFFSET_ULPS = 128
FLOAT32_ULP = 2.0 ** -23  # of 1.0
# The `cube` mode's origin offset, a fraction of the scene diagonal: its impostors' own
# margins (fsgl/visibility/cube.py) need it, not float rounding (at `exact`'s offsets its
# tests fail). 1e-4 until December 2026; at 1e-5 its shadows sit closer to `exact`'s
# (default scene, 96x72: 0.8% of pixels more than 5% apart, 1.8% at 1e-4).
CUBE_SHADOW_OFFSET_RELATIVE = 1e-5


def shadow_offsets(points: np.ndarray) -> np.ndarray:
    """How far an `exact` shadow ray starts off a triangle (..., 3, 3), or off a surface at
    points (..., 1, 3): SHADOW_OFFSET_ULPS float32 ulps of the largest |coordinate|."""
    largest = np.abs(np.asarray(points, np.float64)).max(axis=(-2, -1))
    return (SHADOW_OFFSET_ULPS * FLOAT32_ULP * largest).astype(np.float32)


@dataclass(frozen=True)
class SceneGeometry:
    mesh: Mesh                # all objects, world space
    face_normals: np.ndarray  # (F, 3) float32 unit geometric normals (0 for degenerate faces)
    # Each scene object's faces: mesh.faces[start:stop], in the order of scene.objects.
    object_faces: tuple[slice, ...] = ()
    materials: tuple[Material, ...] = ()  # each scene object's, in the same order
    double_sided: tuple[bool, ...] = ()   # each scene object's: False, the camera sees its front faces only
    vertex_colored: tuple[bool, ...] = ()  # each scene object's: whether its mesh has vertex colours

    @staticmethod
    def from_scene(scene: Scene) -> "SceneGeometry":
        meshes = [o.world_mesh() for o in scene.objects]
        if not meshes:
            empty = Mesh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32),
                         np.zeros((0, 3), np.int32))
            return SceneGeometry(empty, np.zeros((0, 3), np.float32))
        mesh = concatenate(meshes)
        tri = mesh.vertices[mesh.faces].astype(np.float64)
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(cross, axis=1, keepdims=True)
        face_normals = np.where(length > 0, cross / np.maximum(length, 1e-300), 0.0)
        stops = np.cumsum([len(m.faces) for m in meshes])
        object_faces = tuple(slice(int(stop - len(m.faces)), int(stop)) for m, stop in zip(meshes, stops))
        return SceneGeometry(mesh, face_normals.astype(np.float32), object_faces,
                             tuple(o.bsdf for o in scene.objects), tuple(o.double_sided for o in scene.objects),
                             tuple(m.colors is not None for m in meshes))

    @property
    def glossy(self) -> bool:
        """Whether any object is other than diffuse (the lighting pass's GLOSSY_MATERIALS)."""
        return any(m.gpu().kind != DIFFUSE for m in self.materials)

    @property
    def emissive(self) -> bool:
        """Whether any object's emission lights the others (fsgl/emitters.py)."""
        return any(lights_others(m) for m in self.materials)

    @property
    def triangles(self) -> np.ndarray:
        """(F, 3, 3) float32 vertex positions, the BVH's input."""
        return self.mesh.vertices[self.mesh.faces]

    @property
    def is_empty(self) -> bool:
        return len(self.mesh.faces) == 0

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) world bounds (a unit box if empty); computed once, every G-buffer pass uses it."""
        if self.is_empty:
            return np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])
        return self.mesh.bounds.astype(np.float64)

    @cached_property
    def face_objects(self) -> np.ndarray:
        """(F,) int32: the index in scene.objects of each face's object (the `object` AOV)."""
        objects = np.zeros(len(self.mesh.faces), np.int32)
        for index, faces in enumerate(self.object_faces):
            objects[faces] = index
        return objects

    @cached_property
    def face_shadow_offsets(self) -> np.ndarray:
        """(F,) float32: each face's `exact` shadow-ray offset (``shadow_offsets``), written
        by the G-buffer pass to material.w of its pixels."""
        return shadow_offsets(self.triangles)

    def texture_uvs(self, texture_of: Callable[[Material], Texture | None]) -> np.ndarray:
        """(V, 2) each vertex's texture coordinates in the set that its object's texture
        ``texture_of(material)`` reads (Texture.uv_set; set 0 where it has none): the
        objects' vertices are their own in the concatenated mesh."""
        uvs = vertex_uvs(self.mesh)
        for material, faces in zip(self.materials, self.object_faces):
            texture = texture_of(material)
            if texture is not None and texture.uv_set != 0:
                uvs = uvs.copy() if uvs is self.mesh.uvs else uvs
                corners = self.mesh.faces[faces].ravel()
                uvs[corners] = texture_uvs(self.mesh, texture)[corners]
        return uvs

    def cube_shadow_offset(self) -> float:
        """The `cube` mode's origin offset: CUBE_SHADOW_OFFSET_RELATIVE of the diagonal."""
        return CUBE_SHADOW_OFFSET_RELATIVE * max(float(np.linalg.norm(np.ptp(self.bounds, axis=0))), 1e-3)
