"""Triangle meshes: loading (plain PLY by fsgl.ply, the rest through trimesh), vertex
normals, texture coordinates and tangents, transforms.

Texture coordinates are glTF's (docs/conventions.md, "Materials"): (0, 0) the image's
top-left corner, u right, v down. trimesh's are OpenGL's (v up from the bottom: it flips a
glTF's on load and keeps an OBJ's ``vt``), so they are flipped once, here, on the way in.
"""

from __future__ import annotations

import io
import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fsgl.errors import FsglError
from fsgl.gltf_json import KEPT_FIRST_UV_SET, KEPT_SECOND_UV_SET, for_trimesh
from fsgl.image_io import srgb_decode
from fsgl.ply import read_ply_triangles

if TYPE_CHECKING:  # trimesh is imported where a file needs it: it takes a second
    import trimesh

    from fsgl.materials import Texture


# A PLY's texture coordinate sets' vertex properties (trimesh's convention, t = 1 - v): set 0
# what trimesh reads as uv, set 1 fsgl's own (PLY has no standard name for a second set).
PLY_UV_NAMES = (("s", "t"), ("s1", "t1"))


@dataclass(frozen=True)
class Mesh:
    """An indexed triangle mesh: float32 positions and unit normals, int32 faces; optional
    texture coordinates (glTF's: (0, 0) the image's top-left), tangents and vertex colours.

    ``tangents`` (V, 4): xyz a unit tangent along +u, orthogonal to the normal; w = ±1 the
    handedness, bitangent = w · cross(normal, tangent), along -v (towards the image's top
    row: glTF's TANGENT, a normal map's +Y). A mesh made by ``concatenate``
    of parts with and without texture coordinates has zeros for the latter's.

    ``colors`` (V, 4): linear RGBA that multiplies the material's colour (glTF's COLOR_0; a
    PLY's, OBJ's or OFF's vertex colours, sRGB-decoded as those files mean them); a part
    without them is white in a concatenated mesh.

    ``uvs1`` (V, 2): a second texture coordinate set (glTF's TEXCOORD_1), which a Texture of
    ``uv_set`` 1 reads (texture_uvs). The tangents follow set 0 unless ``with_tangents_of``
    made them follow set 1 (where the normal map reads that one).
    """

    vertices: np.ndarray  # (V, 3) float32
    normals: np.ndarray   # (V, 3) float32, unit length
    faces: np.ndarray     # (F, 3) int32
    uvs: np.ndarray | None = None       # (V, 2) float32
    tangents: np.ndarray | None = None  # (V, 4) float32
    colors: np.ndarray | None = None    # (V, 4) float32, linear
    uvs1: np.ndarray | None = None      # (V, 2) float32

    @staticmethod
    def create(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray | None = None,
               source: str = "mesh", uvs: np.ndarray | None = None,
               tangents: np.ndarray | None = None, colors: np.ndarray | None = None,
               uvs1: np.ndarray | None = None) -> "Mesh":
        """Validate arrays; compute smooth area-weighted normals where none are given, and
        tangents from the texture coordinates where there are some and no tangents.

        Degenerate (zero-area) triangles are kept: they cover no pixel and shadow rays
        never hit them (fsgl/visibility/bvh.py). Unusable normals (zero, NaN, Inf, or not one
        per vertex) are replaced by smooth ones, with a warning; unusable texture coordinates
        are dropped and unusable tangents recomputed, with a warning.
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
        # Tangents from the float32 values kept: a mesh written and read back (--save-scene)
        # gets the same ones, bit for bit.
        vertices, normals = vertices.astype(np.float32), normals.astype(np.float32)
        uvs = _usable_uvs(uvs, len(vertices), source)
        if uvs is None:
            tangents = None
        else:
            uvs = uvs.astype(np.float32)
            tangents = _usable_tangents(tangents, normals.astype(np.float64), source)
            if tangents is None:
                tangents = tangents_from_uvs(vertices, normals, uvs, faces)
            tangents = tangents.astype(np.float32)
        uvs1 = _usable_uvs(uvs1, len(vertices), f"{source} (set 1)")
        return Mesh(vertices, normals, faces.astype(np.int32), uvs, tangents, _usable_colors(colors, len(vertices), source),
                    None if uvs1 is None else uvs1.astype(np.float32))

    def with_tangents_of(self, uv_set: int) -> "Mesh":
        """This mesh with its tangents along texture coordinate set ``uv_set``'s +u (the set
        a normal map reads); itself where they already are, or it has no such set."""
        if uv_set == 0 or self.uvs1 is None:
            return self
        return replace(self, tangents=tangents_from_uvs(self.vertices, self.normals, self.uvs1,
                                                        self.faces).astype(np.float32))

    @property
    def uv_sets(self) -> tuple[int, ...]:
        """The texture coordinate sets it has (Texture.uv_set): (0,), (0, 1), (1,) or ()."""
        return tuple(k for k, uvs in enumerate((self.uvs, self.uvs1)) if uvs is not None)

    def transformed(self, matrix: np.ndarray) -> "Mesh":
        """This mesh under a 4×4 object-to-world matrix (normals by the inverse transpose,
        tangents by the matrix itself, kept orthogonal to the new normals; a mirror flips
        the tangents' handedness, as it flips the bitangent against cross(n, t))."""
        m = np.asarray(matrix, dtype=np.float64)
        linear = m[:3, :3]
        v = self.vertices.astype(np.float64) @ linear.T + m[:3, 3]
        normal_matrix = np.linalg.inv(linear).T
        n = self.normals.astype(np.float64) @ normal_matrix.T
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        det = np.linalg.det(linear)
        faces = self.faces if det > 0 else self.faces[:, ::-1]
        tangents = None
        if self.tangents is not None:
            t = self.tangents[:, :3].astype(np.float64) @ linear.T
            w = self.tangents[:, 3:].astype(np.float64) * np.sign(det)
            tangents = np.hstack([_orthonormal_tangents(t, n), w]).astype(np.float32)
        return Mesh(v.astype(np.float32), n.astype(np.float32), np.ascontiguousarray(faces),
                    self.uvs, tangents, self.colors, self.uvs1)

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


def tangents_from_uvs(vertices: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
                      faces: np.ndarray) -> np.ndarray:
    """(V, 4) per-vertex tangents from texture coordinates (glTF's), as MikkTSpace in the
    usual simplified sense: each triangle's tangent (+u) and bitangent (-v, towards the
    image's top) from its position
    and uv deltas, summed per vertex weighted by the triangle's area, Gram–Schmidt against
    the vertex normal; w = sign(dot(cross(n, t), bitangent)). Vertices without a usable
    tangent (all their triangles' uvs degenerate) get any unit one orthogonal to n, w = 1."""
    p = np.asarray(vertices, dtype=np.float64)[faces]
    t = np.asarray(uvs, dtype=np.float64)[faces]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    usable = np.abs(det) > 1e-20
    inverse = np.where(usable, 1.0 / np.where(usable, det, 1.0), 0.0)[:, None]
    face_t = (e1 * d2[:, 1:] - e2 * d1[:, 1:]) * inverse
    # The bitangent towards the image's top, -v: glTF's normal maps have +Y up in the image
    # (MikkTSpace run on OpenGL's v-up coordinates), so their green channel is along it.
    face_b = (e1 * d2[:, :1] - e2 * d1[:, :1]) * inverse
    # Unit directions weighted by area: a triangle's uv scale must not weigh it.
    area = np.linalg.norm(np.cross(e1, e2), axis=1, keepdims=True)
    face_t = _unit_rows(face_t) * area
    face_b = _unit_rows(face_b) * area
    n = np.asarray(normals, dtype=np.float64)
    tangent = _orthonormal_tangents(_sum_per_vertex(face_t, faces, len(n)), n)
    bitangent = _sum_per_vertex(face_b, faces, len(n))
    w = np.where(np.einsum("ij,ij->i", np.cross(n, tangent), bitangent) < 0.0, -1.0, 1.0)
    return np.hstack([tangent, w[:, None]])


def _sum_per_vertex(per_face: np.ndarray, faces: np.ndarray, count: int) -> np.ndarray:
    corners = faces.ravel()
    return np.stack([np.bincount(corners, np.repeat(per_face[:, axis], 3), minlength=count)
                     for axis in range(3)], axis=1)


def _unit_rows(a: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(a, axis=1, keepdims=True)
    return np.where(length > 1e-30, a / np.maximum(length, 1e-30), 0.0)


def _orthonormal_tangents(t: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``t`` made orthogonal to the unit normals ``n`` and unit; where nothing of it is left,
    any unit vector orthogonal to n."""
    t = t - n * np.einsum("ij,ij->i", t, n)[:, None]
    length = np.linalg.norm(t, axis=1, keepdims=True)
    # The axis least along n gives a well-conditioned cross product.
    axis = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    fallback = _unit_rows(np.cross(n, np.cross(axis, n)))
    ok = length > 1e-12 * np.maximum(1.0, np.abs(t).max(axis=1, keepdims=True))
    return np.where(ok, t / np.where(ok, length, 1.0), fallback)


def _usable_uvs(uvs: np.ndarray | None, count: int, source: str) -> np.ndarray | None:
    """(V, 2) float64 texture coordinates, or None where there are none or they cannot be
    used (a warning: the mesh is drawn untextured)."""
    if uvs is None:
        return None
    a = np.asarray(uvs, dtype=np.float64)
    if a.ndim == 2 and a.shape[1] > 2 and a.shape[0] == count:
        a = a[:, :2]  # some writers store (u, v, w)
    if a.shape != (count, 2):
        warnings.warn(f"{source}: {a.shape[0] if a.ndim else 0} texture coordinates for {count} "
                      f"vertices; dropped (the mesh is drawn untextured)", stacklevel=3)
        return None
    if not np.isfinite(a).all():
        warnings.warn(f"{source}: texture coordinates contain NaN or Inf; dropped (the mesh is "
                      f"drawn untextured)", stacklevel=3)
        return None
    return a


def _usable_tangents(tangents: np.ndarray | None, normals: np.ndarray, source: str) -> np.ndarray | None:
    """The given (V, 4) tangents made orthonormal to the normals, or None (computed from the
    uvs instead: a warning where some were given but cannot be used)."""
    if tangents is None:
        return None
    a = np.asarray(tangents, dtype=np.float64)
    usable = (a.shape == (len(normals), 4) and np.isfinite(a).all()
              and bool(np.isin(a[:, 3], (-1.0, 1.0)).all()))
    if usable:
        along = np.abs(np.einsum("ij,ij->i", _unit_rows(a[:, :3]), normals))
        usable = bool((np.linalg.norm(a[:, :3], axis=1) > 1e-12).all() and (along < 1 - 1e-6).all())
    if not usable:
        warnings.warn(f"{source}: unusable tangents (not (V, 4), not finite, w not ±1 or along "
                      f"the normal); computed from the texture coordinates", stacklevel=3)
        return None
    return np.hstack([_orthonormal_tangents(a[:, :3], normals), a[:, 3:]])


def _file_uvs(geometry: trimesh.Trimesh) -> np.ndarray | None:
    """The texture coordinates trimesh read, made glTF's (v down from the image's top row):
    trimesh's have v up from the bottom row (it flips a glTF's; an OBJ's are so). Those of
    a glTF primitive without a material, which read_geometry kept under another name, are
    glTF's already."""
    import trimesh
    kept = (getattr(geometry, "vertex_attributes", None) or {}).get(KEPT_FIRST_UV_SET)
    if kept is not None:
        return np.asarray(kept, dtype=np.float64)
    visual = getattr(geometry, "visual", None)
    uv = getattr(visual, "uv", None) if isinstance(visual, trimesh.visual.TextureVisuals) else None
    if uv is None:
        return None
    uv = np.array(uv, dtype=np.float64)
    if uv.ndim == 2 and uv.shape[1] >= 2:
        uv[:, 1] = 1.0 - uv[:, 1]
    return uv


def _from_trimesh(geometry: trimesh.Trimesh, source: str) -> Mesh:
    return Mesh.create(geometry.vertices, geometry.faces, _file_normals(geometry), source,
                       uvs=_file_uvs(geometry), colors=_file_colors(geometry, source), uvs1=_file_uvs1(geometry))


def _file_uvs1(geometry: trimesh.Trimesh) -> np.ndarray | None:
    """A second texture coordinate set, glTF's (v down): a glTF's TEXCOORD_1 (kept by
    read_geometry under another name, glTF's already) or a PLY's s1, t1 (trimesh's
    convention, as fsgl.scene_writer writes them)."""
    kept = (getattr(geometry, "vertex_attributes", None) or {}).get(KEPT_SECOND_UV_SET)
    if kept is not None:
        return np.asarray(kept, dtype=np.float64)
    raw, names = _ply_vertex_names(geometry) or (None, set())
    s, t = PLY_UV_NAMES[1]
    if not {s, t} <= names:
        return None
    return np.column_stack([np.asarray(raw[s], np.float64).reshape(-1), 1.0 - np.asarray(raw[t], np.float64).reshape(-1)])


def _ply_vertex_names(geometry: trimesh.Trimesh) -> tuple[Any, set[str]] | None:
    """A PLY's raw vertex data as trimesh keeps it, and its column names; None for other files."""
    raw = geometry.metadata.get("_ply_raw", {}).get("vertex", {}).get("data") if geometry.metadata else None
    if raw is None:
        return None
    # trimesh keeps a binary PLY's vertices as one structured array, an ASCII one's as a dict of columns.
    return raw, set(raw) if isinstance(raw, dict) else set(getattr(getattr(raw, "dtype", None), "names", None) or ())


def _file_colors(geometry: trimesh.Trimesh, source: str) -> np.ndarray | None:
    """The vertex colours trimesh read, linear RGBA: a glTF's COLOR_0 is linear (kept by
    trimesh as vertex colours, or beside a material as the ``color`` vertex attribute);
    the colours of other files (PLY, OBJ, OFF) are sRGB-encoded bytes. A PLY with texture
    coordinates too keeps its colours only in trimesh's raw PLY data."""
    import trimesh
    visual = getattr(geometry, "visual", None)
    linear = source.lower().split(":")[0].endswith((".glb", ".gltf"))
    if isinstance(visual, trimesh.visual.ColorVisuals) and visual.kind == "vertex":
        return _decoded(np.asarray(visual.vertex_colors), linear)
    if isinstance(visual, trimesh.visual.TextureVisuals) and "color" in visual.vertex_attributes:
        return _decoded(np.asarray(visual.vertex_attributes["color"]), linear)
    raw, names = _ply_vertex_names(geometry) or (None, set())
    if {"red", "green", "blue"} <= names:
        channels = [np.asarray(raw[name]).reshape(-1) for name in ("red", "green", "blue", "alpha") if name in names]
        return _decoded(np.column_stack(channels), linear)
    return None


def _decoded(colors: np.ndarray, linear: bool) -> np.ndarray:
    """(V, 4) float32 linear RGBA of colours stored as whole numbers (fractions of their
    maximum, sRGB-decoded unless ``linear``) or floats (as they are)."""
    values = colors.astype(np.float64)
    if colors.dtype.kind in "ui":
        values /= np.iinfo(colors.dtype).max
        if not linear:
            values[:, :3] = srgb_decode(values[:, :3])
    if values.shape[1] == 3:
        values = np.column_stack([values, np.ones(len(values))])
    return values[:, :4].astype(np.float32)


def _usable_colors(colors: np.ndarray | None, count: int, source: str) -> np.ndarray | None:
    """(V, 4) float32 vertex colours, or None (with a warning where they were unusable)."""
    if colors is None:
        return None
    colors = np.asarray(colors, dtype=np.float64)
    if colors.ndim != 2 or colors.shape[0] != count or colors.shape[1] not in (3, 4):
        warnings.warn(f"{source}: vertex colours of shape {colors.shape} for {count} vertices; ignored", stacklevel=3)
        return None
    if not np.isfinite(colors).all() or colors.min() < 0:
        warnings.warn(f"{source}: vertex colours hold NaN, Inf or negative values; ignored", stacklevel=3)
        return None
    if colors.shape[1] == 3:
        colors = np.column_stack([colors, np.ones(count)])
    return colors.astype(np.float32)


def _file_normals(mesh: trimesh.Trimesh) -> np.ndarray | None:
    # trimesh keeps normals read from the file in its cache; reading the
    # `vertex_normals` property would silently compute angle-weighted ones instead.
    if "vertex_normals" in mesh._cache:
        return np.asarray(mesh._cache["vertex_normals"])
    return None


def from_trimesh_geometry(geometry: trimesh.Trimesh | trimesh.Scene, source: str = "mesh") -> Mesh:
    """One Mesh from a trimesh Trimesh or Scene (scene nodes flattened with their transforms)."""
    import trimesh
    if isinstance(geometry, trimesh.Trimesh):
        return _from_trimesh(geometry, source)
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
    import trimesh
    parts = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        part = scene.geometry[name]
        if isinstance(part, trimesh.Trimesh) and len(part.faces):
            mesh = _from_trimesh(part, f"{source}: {node}")
            parts.append(ScenePart(str(node), mesh, np.asarray(transform, dtype=np.float64), part))
    if not parts:
        raise FsglError(f"{source}: the file holds no triangle meshes")
    return parts


def vertex_uvs(mesh: Mesh, uv_set: int = 0) -> np.ndarray:
    """(V, 2) texture coordinates of set ``uv_set``, zeros where the mesh has none."""
    uvs = mesh.uvs1 if uv_set == 1 else mesh.uvs
    return np.zeros((len(mesh.vertices), 2), np.float32) if uvs is None else uvs


def texture_uvs(mesh: Mesh, texture: "Texture | None") -> np.ndarray:
    """(V, 2) the texture coordinates ``texture`` reads (its ``uv_set``); set 0's where
    there is no texture."""
    return vertex_uvs(mesh, 0 if texture is None else texture.uv_set)


def vertex_tangents(mesh: Mesh) -> np.ndarray:
    """(V, 4) tangents with handedness, zeros (no normal mapping) where the mesh has none."""
    return np.zeros((len(mesh.vertices), 4), np.float32) if mesh.tangents is None else mesh.tangents


def vertex_alphas(mesh: Mesh) -> np.ndarray:
    """(V,) the vertex colours' alpha, ones where the mesh has no vertex colours."""
    return np.ones(len(mesh.vertices), np.float32) if mesh.colors is None else mesh.colors[:, 3]


def concatenate(parts: list[Mesh]) -> Mesh:
    """One mesh of ``parts``; it has uvs (uvs1, tangents) if any part has, zeros for the others'."""
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
    return Mesh(np.concatenate([p.vertices for p in parts]),
                np.concatenate([p.normals for p in parts]),
                np.concatenate([p.faces + o for p, o in zip(parts, offsets)]).astype(np.int32),
                _concatenate_optional([p.uvs for p in parts], [len(p.vertices) for p in parts], 2),
                _concatenate_optional([p.tangents for p in parts], [len(p.vertices) for p in parts], 4),
                _concatenate_optional([p.colors for p in parts], [len(p.vertices) for p in parts], 4, 1.0),
                _concatenate_optional([p.uvs1 for p in parts], [len(p.vertices) for p in parts], 2))


def _concatenate_optional(arrays: list[np.ndarray | None], counts: list[int], width: int,
                          missing: float = 0.0) -> np.ndarray | None:
    if all(a is None for a in arrays):
        return None
    return np.concatenate([np.full((n, width), missing, np.float32) if a is None else a
                           for a, n in zip(arrays, counts)]).astype(np.float32)


def load_mesh(path: Path) -> Mesh:
    """Load any format trimesh reads; the file's own vertex normals are kept. A plain PLY
    (fsgl.ply) is read without trimesh, into the same arrays."""
    return load_plain_ply(path) or from_trimesh_geometry(read_geometry(path), source=str(path))


def load_plain_ply(path: Path) -> Mesh | None:
    """The mesh of a plain binary PLY (positions, normals, triangles: fsgl.ply), as trimesh
    would give it; None for any other file, which trimesh must read."""
    _check_mesh_file(path)
    if Path(path).suffix.lower() != ".ply":
        return None
    try:
        ply = read_ply_triangles(path)
    except OSError as exc:
        raise FsglError(f"cannot read mesh {path}: {exc.strerror or exc}") from None
    return None if ply is None else Mesh.create(ply.vertices, ply.faces, ply.normals, str(path))


def _check_mesh_file(path: Path) -> None:
    if not os.path.isfile(path):  # also False for names the OS cannot take
        raise FsglError(f"mesh file not found: {path}")
    if os.path.getsize(path) == 0:
        raise FsglError(f"cannot read mesh {path}: the file is empty")


def read_geometry(path: Path) -> trimesh.parent.Geometry:
    """What trimesh reads from ``path``, unprocessed; a one-line FsglError for a missing,
    empty or unreadable file."""
    import trimesh
    _check_mesh_file(path)
    renamed = for_trimesh(path) if path.suffix.lower() in (".glb", ".gltf") else None
    try:
        if renamed is None:
            geometry = trimesh.load(str(path), process=False)
        else:  # from memory, as fsgl.gltf_json.for_trimesh made it; external files resolved beside the original
            geometry = trimesh.load(io.BytesIO(renamed.data), file_type=renamed.file_type, process=False,
                                    resolver=trimesh.resolvers.FilePathResolver(str(renamed.folder / path.name)))
    except ImportError as exc:  # trimesh guesses the text encoding of non-UTF-8 files with it
        raise FsglError(f"cannot read mesh {path}: not UTF-8 text, and reading it needs the "
                        f"package {exc.name}") from None
    except Exception as exc:  # trimesh raises many types for corrupt files
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FsglError(f"cannot read mesh {path}: {reason}") from None
    return geometry
