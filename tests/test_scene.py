"""Scene files: the docs/conventions.md TOML format, its checks, and the object matrix convention."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from fsgl.errors import FsglError
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Camera, Environment, Scene, load_scene, object_matrix


def scene_file(tmp_path: Path, body: str, mesh: trimesh.Trimesh | None = None) -> Path:
    (tmp_path / "meshes").mkdir(exist_ok=True)
    (mesh or trimesh.creation.box()).export(tmp_path / "meshes" / "m.ply")
    path = tmp_path / "scene.toml"
    path.write_text(body)
    return path


BASE = '[environment]\nconstant = [1.0, 1.0, 1.0]\n[[object]]\nmesh = "meshes/m.ply"\n'


def test_default_scene_loads():
    scene = load_scene(DEFAULT_SCENE)
    assert len(scene.objects) >= 3
    assert scene.environment.path is not None and scene.environment.path.is_file()


def test_relative_paths_resolve_against_scene_file(tmp_path, monkeypatch):
    path = scene_file(tmp_path, BASE)
    monkeypatch.chdir("/")
    scene = load_scene(path)
    assert len(scene.objects[0].mesh.faces) == 12


def test_syntax_error_names_line(tmp_path):
    path = scene_file(tmp_path, "[camera]\nfov_y = = 3\n")
    with pytest.raises(FsglError, match="line 2"):
        load_scene(path)


@pytest.mark.parametrize("body, message", [
    ("[camera]\nfovy = 30\n" + BASE, "unknown key fovy"),
    ("[camrea]\n" + BASE, "unknown section camrea"),
    ('[camera]\nwidth = "big"\n' + BASE, "width: expected int"),
    ("[camera]\neye = [0, 1, 2]\ntarget = [0, 1, 2]\n" + BASE, "eye equals camera.target"),
    ("[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nup = [0, 0, 1]\n" + BASE, "parallel"),
    ("[camera]\nwidth = 0\n" + BASE, "width must be"),
    ("[camera]\nheight = 100000\n" + BASE, "height must be"),
    ('[environment]\npath = "nothere.exr"\nconstant = [1, 1, 1]\n', "exactly one"),
    ("[[object]]\nmesh = \"meshes/m.ply\"\n", "needs 'path'"),
    ('[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "missing.ply"\n', "mesh file not found"),
    (BASE + "albedo = [2, 0, 0]\n", "albedo"),
])
def test_bad_scene_files_give_one_line_errors(tmp_path, body, message):
    with pytest.raises(FsglError, match=message) as info:
        load_scene(scene_file(tmp_path, body))
    assert "\n" not in str(info.value)


def test_object_matrix_is_T_Rz_Ry_Rx_S():
    m = object_matrix([1, 2, 3], [90, 0, 0], 2.0)
    # Scale first, then Rx(90) takes +Y to +Z, then translate.
    np.testing.assert_allclose(m @ [0, 1, 0, 1], [1, 2, 5, 1], atol=1e-12)
    m = object_matrix([0, 0, 0], [90, 90, 0], 1.0)
    # Rx first: +Y -> +Z; then Ry(90): +Z -> +X.
    np.testing.assert_allclose(m @ [0, 1, 0, 1], [1, 0, 0, 1], atol=1e-12)


def test_mesh_file_normals_are_kept(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=1)
    odd = np.tile([[0.0, 1.0, 0.0]], (len(sphere.vertices), 1))
    with_normals = trimesh.Trimesh(sphere.vertices, sphere.faces, vertex_normals=odd, process=False)
    path = scene_file(tmp_path, BASE, with_normals)
    np.testing.assert_allclose(load_scene(path).objects[0].mesh.normals, odd, atol=1e-6)


def test_missing_normals_are_area_weighted(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2)
    path = tmp_path / "s.stl"  # STL carries no vertex normals
    sphere.export(path)
    scene = load_scene({"environment": {"constant": [1, 1, 1]}, "object": [{"mesh": str(path)}]})
    mesh = scene.objects[0].mesh
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-5)


def test_camera_rays_follow_design_convention():
    camera = Camera(eye=(0, 0, 0), target=(0, 0, -1), up=(0, 1, 0), fov_y=90.0, width=4, height=2)
    d = camera.ray_directions()
    assert d[0, -1, 0] > 0 and d[0, -1, 1] > 0  # top-right pixel looks right and up
    assert d[1, 0, 0] < 0 and d[1, 0, 1] < 0    # bottom-left looks left and down
    half = math.tan(math.radians(45.0))
    np.testing.assert_allclose(d[0, 3] / -d[0, 3, 2], [0.75 * 2 * half, 0.5 * half, -1], atol=1e-12)


def test_from_trimesh_and_pyrender():
    box = trimesh.creation.box()
    env = Environment(constant=(1.0, 1.0, 1.0))
    scene = Scene.from_trimesh(box, env)
    assert len(scene.objects) == 1 and scene.camera.width == 512
    pyrender = pytest.importorskip("pyrender")
    pr_scene = pyrender.Scene()
    material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[0.2, 0.4, 0.6, 1.0])
    pose = np.eye(4)
    pose[:3, 3] = [0.5, 0, 0]
    pr_scene.add(pyrender.Mesh.from_trimesh(box, material=material), pose=pose)
    cam_pose = np.eye(4)
    cam_pose[:3, 3] = [0, 0, 4]
    pr_scene.add(pyrender.PerspectiveCamera(yfov=math.radians(40)), pose=cam_pose)
    scene = Scene.from_pyrender(pr_scene, env, width=64, height=48)
    assert scene.objects[0].albedo == pytest.approx((0.2, 0.4, 0.6))
    assert scene.camera.fov_y == pytest.approx(40)
    np.testing.assert_allclose(scene.camera.target, [0, 0, 3])
    np.testing.assert_allclose(scene.objects[0].world_mesh().bounds.mean(axis=0), [0.5, 0, 0], atol=1e-6)
