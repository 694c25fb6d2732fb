"""Mesh texture coordinates and tangents (fsgl/mesh.py): glTF's uv convention whatever the
file format, tangents from the uvs, and both kept through create, transformed,
concatenate and the PLY that --save-scene writes."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import trimesh

from fsgl.mesh import Mesh, concatenate, load_mesh, tangents_from_uvs
from fsgl.scene import SceneObject
from fsgl.scene_writer import _ply_bytes
from gltf_files import QUAD_FACES, QUAD_POSITIONS, QUAD_UVS, quad_gltf, quad_obj


def quad(uvs: np.ndarray = QUAD_UVS) -> Mesh:
    return Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=uvs)


def bitangents(mesh: Mesh) -> np.ndarray:
    return mesh.tangents[:, 3:] * np.cross(mesh.normals, mesh.tangents[:, :3])


def test_a_planar_quad_has_its_tangent_along_u_and_its_bitangent_towards_the_image_top():
    mesh = quad()
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 4, atol=1e-7)
    np.testing.assert_allclose(mesh.tangents, [[1, 0, 0, 1]] * 4, atol=1e-7)  # +u is +x
    np.testing.assert_allclose(bitangents(mesh), [[0, 1, 0]] * 4, atol=1e-7)  # -v: the image's top at y = 1


def test_mirrored_uvs_flip_the_handedness():
    mirrored = quad(QUAD_UVS * [-1, 1] + [1, 0])  # u runs right to left
    np.testing.assert_allclose(mirrored.tangents, [[-1, 0, 0, -1]] * 4, atol=1e-7)
    np.testing.assert_allclose(bitangents(mirrored), [[0, 1, 0]] * 4, atol=1e-7)
    flipped = quad(QUAD_UVS * [1, -1] + [0, 1])  # v runs up: the image upside down
    np.testing.assert_allclose(flipped.tangents, [[1, 0, 0, -1]] * 4, atol=1e-7)
    np.testing.assert_allclose(bitangents(flipped), [[0, -1, 0]] * 4, atol=1e-7)


def test_tangents_on_a_curved_mesh_are_unit_orthogonal_and_follow_u():
    sphere = trimesh.creation.uv_sphere(count=[16, 16])
    v = sphere.vertices
    uvs = np.c_[np.arctan2(v[:, 1], v[:, 0]) / (2 * np.pi) % 1.0, 0.5 - np.arcsin(np.clip(v[:, 2], -1, 1)) / np.pi]
    mesh = Mesh.create(v, sphere.faces, uvs=uvs)
    t, n = mesh.tangents[:, :3].astype(np.float64), mesh.normals.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-6)
    assert np.abs(np.einsum("ij,ij->i", t, n)).max() < 1e-6
    assert set(np.unique(mesh.tangents[:, 3])) <= {-1.0, 1.0}
    # Away from the poles and the seam, +u is the direction of increasing longitude.
    away = (np.abs(v[:, 2]) < 0.8) & (uvs[:, 0] > 0.1) & (uvs[:, 0] < 0.9)
    east = np.c_[-v[:, 1], v[:, 0], np.zeros(len(v))][away]
    east /= np.linalg.norm(east, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", t[away], east).min() > 0.95


def test_degenerate_uvs_give_a_unit_tangent_orthogonal_to_the_normal():
    tangents = tangents_from_uvs(QUAD_POSITIONS, np.tile([0.0, 0.0, 1.0], (4, 1)), np.zeros((4, 2)),
                                 QUAD_FACES.astype(np.int64))
    np.testing.assert_allclose(np.linalg.norm(tangents[:, :3], axis=1), 1.0)
    np.testing.assert_allclose(tangents[:, 2], 0.0, atol=1e-12)
    np.testing.assert_array_equal(tangents[:, 3], 1.0)


@pytest.mark.parametrize("matrix", [
    trimesh.transformations.compose_matrix(angles=[0.3, -1.1, 0.7], translate=[1, 2, 3]),
    np.diag([3.0, 0.5, 1.0, 1.0]) @ trimesh.transformations.rotation_matrix(0.8, [1, 1, 0]),
    np.diag([-1.0, 1.0, 1.0, 1.0]),
    np.array([[1, 0.7, 0, 0], [0, 1, 0.2, 0], [0, 0, 2, 0], [0, 0, 0, 1.0]]),
])
def test_transformed_tangents_stay_unit_orthogonal_and_follow_the_surface(matrix):
    sphere = trimesh.creation.icosphere(2)
    uvs = sphere.vertices[:, :2] * 0.5 + 0.5
    mesh = Mesh.create(sphere.vertices, sphere.faces, uvs=uvs)
    moved = mesh.transformed(matrix)
    t, n = moved.tangents[:, :3].astype(np.float64), moved.normals.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-6)
    assert np.abs(np.einsum("ij,ij->i", t, n)).max() < 1e-5
    np.testing.assert_array_equal(moved.uvs, mesh.uvs)
    # The frame of tangents computed from the moved mesh itself, handedness included (away
    # from the fold at z = 0, where this projection's uvs mirror and the frame is ill-posed).
    again = Mesh.create(moved.vertices, moved.faces, moved.normals, uvs=moved.uvs)
    clear = np.abs(mesh.normals[:, 2]) > 0.3
    np.testing.assert_array_equal(moved.tangents[clear, 3], again.tangents[clear, 3])
    assert np.einsum("ij,ij->i", t[clear], again.tangents[clear, :3]).min() > 0.98
    w = mesh.tangents[:, 3] * np.sign(np.linalg.det(np.asarray(matrix)[:3, :3]))
    np.testing.assert_array_equal(moved.tangents[:, 3], w)


def test_create_drops_unusable_uvs_and_recomputes_unusable_tangents():
    with pytest.warns(UserWarning, match="3 texture coordinates for 4 vertices"):
        assert Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=QUAD_UVS[:3]).uvs is None
    with pytest.warns(UserWarning, match="NaN or Inf"):
        mesh = Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=QUAD_UVS * [np.nan, 1])
    assert mesh.uvs is None and mesh.tangents is None
    with pytest.warns(UserWarning, match="unusable tangents"):
        mesh = Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=QUAD_UVS, tangents=np.tile([0, 0, 1, 1.0], (4, 1)))
    np.testing.assert_allclose(mesh.tangents, quad().tangents)
    given = np.tile([1.0, 1.0, 0.5, -1.0], (4, 1))  # kept: made unit and orthogonal to n
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kept = Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=QUAD_UVS, tangents=given)
    np.testing.assert_allclose(kept.tangents, np.tile([2 ** -0.5, 2 ** -0.5, 0, -1], (4, 1)), atol=1e-7)
    assert Mesh.create(QUAD_POSITIONS, QUAD_FACES).tangents is None
    assert kept.uvs.dtype == np.float32 and kept.tangents.dtype == np.float32


def test_concatenate_gives_parts_without_uvs_zeros():
    plain = Mesh.create(QUAD_POSITIONS, QUAD_FACES)
    assert concatenate([plain, plain]).uvs is None and concatenate([plain, plain]).tangents is None
    both = concatenate([quad(), plain])
    np.testing.assert_array_equal(both.uvs, np.r_[QUAD_UVS, np.zeros((4, 2))])
    np.testing.assert_array_equal(both.tangents[:4], quad().tangents)
    np.testing.assert_array_equal(both.tangents[4:], 0.0)


def test_gltf_uvs_are_the_files_texcoords(tmp_path):
    """trimesh flips a glTF's v on loading; fsgl gives back exactly what the file holds."""
    path = quad_gltf(tmp_path / "q.gltf", {"pbrMetallicRoughness": {}})
    assert json.loads(path.read_text())["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] == 2
    mesh = load_mesh(path)
    np.testing.assert_array_equal(mesh.vertices, QUAD_POSITIONS)
    np.testing.assert_array_equal(mesh.uvs, QUAD_UVS)
    # uv (0, 0), the image's top-left, is at the quad's top-left corner.
    np.testing.assert_array_equal(mesh.vertices[np.all(mesh.uvs == 0, axis=1)], [[0, 1, 0]])


def test_obj_uvs_are_flipped_to_gltfs_convention(tmp_path):
    """OBJ's vt has v up from the image's bottom: the same quad, the same uvs as the glTF."""
    mesh = load_mesh(quad_obj(tmp_path, mtl=None))
    order = [int(np.flatnonzero((mesh.vertices == p).all(axis=1))[0]) for p in QUAD_POSITIONS]
    np.testing.assert_array_equal(mesh.uvs[order], QUAD_UVS)


def test_saved_ply_keeps_the_uvs_exactly(tmp_path):
    sphere = trimesh.creation.icosphere(2)
    rng = np.random.default_rng(5)
    uvs = rng.random((len(sphere.vertices), 2)).astype(np.float32) * 4 - 2
    uvs[:3] = [[1e-9, 3e-8], [0.0, 1.0], [1 - 2 ** -24, 2 ** -30]]  # where 1 - v rounds in float32
    mesh = Mesh.create(sphere.vertices, sphere.faces, uvs=uvs)
    (tmp_path / "m.ply").write_bytes(_ply_bytes(mesh))
    back = load_mesh(tmp_path / "m.ply")
    for name in ("vertices", "normals", "faces", "uvs", "tangents"):
        np.testing.assert_array_equal(getattr(back, name), getattr(mesh, name), err_msg=name)
    SceneObject(back)  # still a valid object
