"""Triangle meshes: loading through trimesh, vertex normals, transforms."""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from fsgl.errors import FsglError


@dataclass(frozen=True)
class Mesh:
    """An indexed triangle mesh: float32 positions and unit normals, int32 faces."""

    vertices: np.ndarray  # (V, 3) float32
    normals: np.ndarray   # (V, 3) float32, unit length
    faces: np.ndarray     # (F, 3) int32

    @staticmethod
    def create(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray | None = None,
               source: str = "mesh") -> "Mesh":
        """Validate arrays; compute smooth area-weighted normals where none are given.

        Degenerate (zero-area) triangles are kept: they cover no pixel and shadow rays
        never hit them (fsgl/visibility/bvh.py). Unusable normals (zero, NaN, Inf, or not one
        per vertex) are replaced by smooth ones, with a warning.
        """
        vertices = np.ascontiguousarray(vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
        if len(faces) == 0 or len(vertices) == 0:
            raise FsglError(f"{source}: the mesh has no triangles")
        if faces.min() < 0 or faces.max() >= len(vertices):
            raise FsglError(f"{source}: a face refers to a vertex that does not exist")
        if not np.isfinite(vertices).all():
            raise FsglError(f"{source}: vertex positions contain NaN or Inf")
        if np.abs(vertices).max() > np.finfo(np.float32).max:
            raise FsglError(f"{source}: vertex positions exceed the float32 range")
        if normals is not None:
            normals = np.asarray(normals, dtype=np.float64)
            if normals.size != vertices.size:
                warnings.warn(f"{source}: {normals.size // 3} normals for {len(vertices)} vertices; "
                              f"computing smooth ones instead", stacklevel=2)
                normals = None
            else:
                normals = normals.reshape(-1, 3)
        if normals is None:
            normals = area_weighted_normals(vertices, faces)
        else:
            with np.errstate(over="ignore", invalid="ignore"):
                length = np.linalg.norm(normals, axis=1, keepdims=True)
            usable = np.isfinite(length) & (length > 1e-12)
            if not usable.all():
                warnings.warn(f"{source}: {int((~usable).sum())} vertex normals are zero, NaN or Inf; "
                              f"replaced by smooth area-weighted ones", stacklevel=2)
                smooth = area_weighted_normals(vertices, faces)
                normals = np.where(usable, normals / np.where(usable, length, 1.0), smooth)
            else:
                normals = normals / length
        return Mesh(vertices.astype(np.float32), normals.astype(np.float32), faces.astype(np.int32))

    def transformed(self, matrix: np.ndarray) -> "Mesh":
        """This mesh under a 4×4 object-to-world matrix (normals by the inverse transpose)."""
        m = np.asarray(matrix, dtype=np.float64)
        v = self.vertices.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
        normal_matrix = np.linalg.inv(m[:3, :3]).T
        n = self.normals.astype(np.float64) @ normal_matrix.T
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        faces = self.faces if np.linalg.det(m[:3, :3]) > 0 else self.faces[:, ::-1]
        return Mesh(v.astype(np.float32), n.astype(np.float32), np.ascontiguousarray(faces))

    @property
    def bounds(self) -> np.ndarray:
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])


def area_weighted_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Smooth vertex normals: the sum of adjacent face normals weighted by face area."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # |cross| = 2 * area
    # Per-axis bincount over the three corners: ~10x faster than np.add.at on big meshes.
    corners = faces.ravel()
    acc = np.stack([np.bincount(corners, np.repeat(cross[:, axis], 3), minlength=len(vertices))
                    for axis in range(3)], axis=1)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    fallback = np.array([0.0, 1.0, 0.0])  # isolated or fully degenerate vertices
    return np.where(length > 1e-30, acc / np.maximum(length, 1e-30), fallback)


def _file_normals(mesh: trimesh.Trimesh) -> np.ndarray | None:
    # trimesh keeps normals read from the file in its cache; reading the
    # `vertex_normals` property would silently compute angle-weighted ones instead.
    if "vertex_normals" in mesh._cache:
        return np.asarray(mesh._cache["vertex_normals"])
    return None


def from_trimesh_geometry(geometry: trimesh.Trimesh | trimesh.Scene, source: str = "mesh") -> Mesh:
    """One Mesh from a trimesh Trimesh or Scene (scene nodes flattened with their transforms)."""
    if isinstance(geometry, trimesh.Trimesh):
        return Mesh.create(geometry.vertices, geometry.faces, _file_normals(geometry), source)
    if isinstance(geometry, trimesh.Scene):
        return concatenate([part.mesh.transformed(part.transform) for part in scene_parts(geometry, source)])
    kind = "only points" if isinstance(geometry, trimesh.PointCloud) else type(geometry).__name__
    raise FsglError(f"{source}: the file holds no triangles ({kind})")


@dataclass(frozen=True)
class ScenePart:
    """One placed mesh of a trimesh Scene: a node of its graph that holds triangles."""

    node: str
    mesh: Mesh                  # in the node's own coordinates
    transform: np.ndarray       # (4, 4) node to world, the node's parents included
    geometry: trimesh.Trimesh   # what trimesh read, with its material


def scene_parts(scene: trimesh.Scene, source: str = "mesh") -> list[ScenePart]:
    """The triangle meshes of a trimesh Scene with their world transforms; points, lines
    and empty meshes are left out, and a scene with none is an FsglError."""
    parts = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        part = scene.geometry[name]
        if isinstance(part, trimesh.Trimesh) and len(part.faces):
            mesh = Mesh.create(part.vertices, part.faces, _file_normals(part), f"{source}: {node}")
            parts.append(ScenePart(str(node), mesh, np.asarray(transform, dtype=np.float64), part))
    if not parts:
        raise FsglError(f"{source}: the file holds no triangle meshes")
    return parts


def concatenate(parts: list[Mesh]) -> Mesh:
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
    return Mesh(np.concatenate([p.vertices for p in parts]),
                np.concatenate([p.normals for p in parts]),
                np.concatenate([p.faces + o for p, o in zip(parts, offsets)]).astype(np.int32))


def load_mesh(path: Path) -> Mesh:
    """Load any format trimesh reads; the file's own vertex normals are kept."""
    return from_trimesh_geometry(read_geometry(path), source=str(path))


def read_geometry(path: Path) -> trimesh.parent.Geometry:
    """What trimesh reads from ``path``, unprocessed; a one-line FsglError for a missing,
    empty or unreadable file."""
    if not os.path.isfile(path):  # also False for names the OS cannot take
        raise FsglError(f"mesh file not found: {path}")
    if os.path.getsize(path) == 0:
        raise FsglError(f"cannot read mesh {path}: the file is empty")
    try:
        geometry = trimesh.load(str(path), process=False)
    except ImportError as exc:  # trimesh guesses the text encoding of non-UTF-8 files with it
        raise FsglError(f"cannot read mesh {path}: not UTF-8 text, and reading it needs the "
                        f"package {exc.name}") from None
    except Exception as exc:  # trimesh raises many types for corrupt files
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FsglError(f"cannot read mesh {path}: {reason}") from None
    return geometry
