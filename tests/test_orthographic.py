"""Orthographic cameras (fsgl.scene.Camera projection="orthographic", docs/conventions.md 4):
parallel rays from the image plane, in the G-buffer, the lighting pass, scene files, glTF
files, pyrender scenes and `fsgl info`. Against Mitsuba's orthographic sensor:
tests/test_reference_mitsuba.py (`ortho-clear_sky`); footprints: tests/test_footprint.py."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from fsgl.errors import FsglError
from fsgl.mesh import from_trimesh_geometry
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene, object_matrix
from fsgl.scene_writer import save_scene

from conftest import flat_shaded
from gltf_files import quad_gltf

ORTHO = Camera(eye=(0.3, 1.2, 2.0), target=(0.0, 0.3, 0.0), up=(0.0, 1.0, 0.0), width=64, height=48,
               projection="orthographic", ortho_height=1.8)


def default_scene_seen_by(camera: Camera) -> Scene:
    return replace(load_scene(DEFAULT_SCENE), camera=camera)


def test_every_pixel_sees_along_the_view_axis_from_its_point_on_the_image_plane(gl_ctx):
    """The G-buffer's position of each pixel lies on that pixel's parallel ray: its offset
    from the ray's origin runs along the view direction, to float precision."""
    renderer = Renderer(default_scene_seen_by(ORTHO), gl_ctx)
    try:
        position = renderer.gbuffer().read("position")
    finally:
        renderer.release()
    covered = position[..., 3] > 0
    assert covered.mean() > 0.9
    offset = position[..., :3] - ORTHO.ray_origins()
    forward = ORTHO.basis()[2]
    across = offset - (offset @ forward)[..., None] * forward
    pixel = ORTHO.ortho_height / ORTHO.height
    assert np.abs(across[covered]).max() < 1e-3 * pixel
    assert ((offset @ forward)[covered] > 0).all()  # in front of the image plane


def test_an_orthographic_white_furnace_is_albedo_times_the_sky(gl_ctx):
    """A lone convex object under a constant sky, seen orthographically: albedo x L in every
    covered pixel (the view direction, parallel now, changes nothing for a Lambertian)."""
    import trimesh
    sphere = from_trimesh_geometry(flat_shaded(trimesh.creation.icosphere(subdivisions=3)))  # shading = geometry
    camera = replace(ORTHO, target=(0.0, 0.0, 0.0), ortho_height=2.5)
    scene = Scene(camera, Environment(constant=(1.0, 0.5, 2.0)), (SceneObject(sphere, albedo=(0.7, 0.5, 0.3)),))
    renderer = Renderer(scene, gl_ctx)
    try:
        covered = renderer.gbuffer().read("position")[..., 3] > 0
        image = renderer.render("brdf", spp=32, aa=1)
    finally:
        renderer.release()
    assert 0.2 < covered.mean() < 0.9
    np.testing.assert_allclose(image[covered], np.broadcast_to([0.7, 0.25, 0.6], image[covered].shape), rtol=1e-3)


def test_the_background_is_the_sky_along_the_view_direction(gl_ctx):
    """Parallel rays see one direction of the environment: every background pixel alike,
    the map's radiance there (a camera looking up over the scene sees only sky)."""
    from fsgl.envmap import EnvironmentMap
    camera = replace(ORTHO, eye=(0.0, 5.0, 0.0), target=(0.3, 6.0, -0.4))
    scene = default_scene_seen_by(camera)
    renderer = Renderer(scene, gl_ctx)
    try:
        image = renderer.render("mis", 4, aa=1)
    finally:
        renderer.release()
    expected = EnvironmentMap.load(scene.environment).lookup(camera.basis()[2])
    np.testing.assert_allclose(image.reshape(-1, 3), np.broadcast_to(expected, (image.size // 3, 3)), rtol=1e-5)


def test_a_scene_file_keeps_an_orthographic_camera(tmp_path):
    scene = default_scene_seen_by(ORTHO)
    save_scene(scene, tmp_path / "ortho.toml")
    again = load_scene(tmp_path / "ortho.toml")
    assert again.camera == ORTHO
    assert 'projection = "orthographic"' in (tmp_path / "ortho.toml").read_text()
    save_scene(load_scene(DEFAULT_SCENE), tmp_path / "pinhole.toml")  # a perspective camera says nothing new
    assert "projection" not in (tmp_path / "pinhole.toml").read_text()


@pytest.mark.parametrize("change, message", [
    ({"projection": "fisheye"}, "camera.projection must be one of perspective, orthographic"),
    ({"ortho_height": 0.0}, "camera.ortho_height must be a positive number"),
    ({"ortho_height": float("nan")}, "camera.ortho_height must be a positive number"),
])
def test_a_bad_orthographic_camera_is_a_one_line_error(change, message):
    with pytest.raises(FsglError, match=message) as caught:
        replace(ORTHO, **change)
    assert "\n" not in str(caught.value)


def test_a_gltf_orthographic_camera_renders_and_is_listed(tmp_path, capsys):
    """`fsgl render model.glb --camera 0` with the file's orthographic camera (xmag 2, ymag 1:
    4 x 2 units), and `fsgl info` lists it."""
    from fsgl.cli import main
    path = quad_gltf(tmp_path / "quad.gltf", None)
    header = json.loads(path.read_text())
    header["cameras"] = [{"type": "orthographic", "name": "plan",
                          "orthographic": {"xmag": 2.0, "ymag": 1.0, "znear": 0.01, "zfar": 50.0}}]
    header["nodes"].append({"camera": 0, "translation": [0.0, 0.0, 4.0]})
    header["scenes"][0]["nodes"].append(len(header["nodes"]) - 1)
    path.write_text(json.dumps(header))
    assert main(["info", str(path)]) == 0
    assert "0  'plan'  orthographic, 2 units high, aspect 2" in capsys.readouterr().out
    assert main(["render", str(path), "--camera", "plan", "--height", "20", "--spp", "2", "--quiet",
                 "-o", str(tmp_path / "plan.exr")]) == 0
    assert "(40x20," in capsys.readouterr().out


def test_from_pyrender_maps_an_orthographic_camera():
    pyrender = pytest.importorskip("pyrender")
    import trimesh
    scene = pyrender.Scene()
    scene.add(pyrender.Mesh.from_trimesh(trimesh.creation.box()))
    scene.add(pyrender.OrthographicCamera(xmag=1.5, ymag=0.75), pose=object_matrix((0.0, 0.0, 4.0), (0, 0, 0), 1.0))
    camera = Scene.from_pyrender(scene, Environment(constant=(1.0, 1.0, 1.0)), width=80, height=40).camera
    assert camera.orthographic and camera.ortho_height == 1.5 and camera.eye == (0.0, 0.0, 4.0)
