"""The whole scene flattened into world-space arrays for the GPU passes."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fsgl.materials import Material, lights_others
from fsgl.materials.material import DIFFUSE
from fsgl.mesh import Mesh, concatenate
from fsgl.scene import Scene

SHADOW_OFFSET_RELATIVE = 1e-4  # shadow-ray origin offset, as a fraction of the scene diagonal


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

    def shadow_offset(self) -> float:
        return SHADOW_OFFSET_RELATIVE * max(float(np.linalg.norm(np.ptp(self.bounds, axis=0))), 1e-3)
