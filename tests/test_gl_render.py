"""The renderer on the headless GL context: invariants with exact answers."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from fsgl.envmap import EnvironmentMap
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene
from fsgl.mesh import from_trimesh_geometry

from conftest import flat_shaded

SMALL = dict(width=64, height=48)


def furnace_scene(mesh: trimesh.Trimesh, albedo=(0.7, 0.5, 0.3), radiance=(1.0, 0.5, 2.0)) -> Scene:
    camera = Camera(eye=(0.3, 1.0, 3.0), target=(0, 0, 0), fov_y=45.0, **SMALL)
    obj = SceneObject(from_trimesh_geometry(mesh), albedo=albedo, name="convex")
    return Scene(camera, Environment(constant=radiance), (obj,))


@pytest.mark.parametrize("shape", ["box", "icosphere"])
def test_white_furnace_brdf_is_exact_for_any_spp(gl_ctx, shape):
    mesh = trimesh.creation.box() if shape == "box" else trimesh.creation.icosphere(subdivisions=2)
    scene = furnace_scene(flat_shaded(mesh))
    renderer = Renderer(scene, gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    assert covered.sum() > 300
    expected = np.array([0.7 * 1.0, 0.5 * 0.5, 0.3 * 2.0], np.float32)
    for spp in (1, 7, 32):
        image = renderer.render("brdf", spp=spp, seed=spp, aa=1)  # per pixel: centres
        np.testing.assert_allclose(image[covered], np.broadcast_to(expected, image[covered].shape),
                                   rtol=1e-3, atol=0)
        np.testing.assert_allclose(image[~covered], np.broadcast_to([1.0, 0.5, 2.0], image[~covered].shape),
                                   rtol=1e-6)
    renderer.release()


@pytest.mark.parametrize("rotation", [0.0, 37.5, 90.0, 200.0])
def test_background_is_the_map_by_the_design_convention(gl_ctx, rotation):
    scene = load_scene(DEFAULT_SCENE).with_overrides(
        width=96, height=72,
        environment=Environment(path=ASSETS_DIR / "env" / "clear_sky.exr", rotation_deg=rotation))
    renderer = Renderer(scene, gl_ctx)
    background = renderer.gbuffer().read("position")[..., 3] == 0
    assert background.sum() > 500
    image = renderer.render("brdf", spp=1, aa=1)
    expected = EnvironmentMap.load(scene.environment).lookup(scene.camera.ray_directions())
    np.testing.assert_allclose(image[background], expected[background], rtol=1e-3, atol=1e-4)
    renderer.release()


def test_gbuffer_depth_agrees_with_pyrender(gl_ctx, tmp_path):
    pytest.importorskip("pyrender")
    knot_path = ASSETS_DIR / "meshes" / "torus_knot.ply"
    knot = trimesh.load(knot_path, process=False)
    camera = Camera(eye=(0.4, 0.9, 2.2), target=(0, 0.2, 0), fov_y=40.0, width=120, height=90)
    scene = Scene(camera, Environment(constant=(1, 1, 1)),
                  (SceneObject(from_trimesh_geometry(knot), name="knot"),))
    renderer = Renderer(scene, gl_ctx)
    gbuffer = renderer.gbuffer()
    ours = gbuffer.read("normal")[..., 3]
    positions = gbuffer.read("position")
    ours_covered, positions = positions[..., 3] > 0, positions[..., :3]
    renderer.release()
    depth = pyrender_depth(tmp_path, knot_path, camera)
    theirs_covered = depth > 0
    assert ours_covered.sum() > 1000
    assert (ours_covered != theirs_covered).sum() < 0.05 * ours_covered.sum()  # silhouettes differ
    inner = interior(ours_covered) & interior(theirs_covered)
    # pyrender renders into a 4x multisampled framebuffer and its depth comes from one
    # sample, up to half a pixel off the centre; allow that much movement along the slope.
    gy, gx = np.gradient(depth)
    slack = 0.6 * (np.abs(gx) + np.abs(gy)) + 1e-4 * depth
    within = np.abs(ours - depth) <= slack
    assert within[inner].mean() > 0.99
    assert np.mean(ours[inner] / depth[inner]) == pytest.approx(1.0, abs=5e-4)  # no bias
    # Our G-buffer samples exactly at pixel centres: positions lie on the centre rays.
    rays = camera.ray_directions()
    to_surface = positions - np.asarray(camera.eye)
    to_surface /= np.linalg.norm(to_surface, axis=-1, keepdims=True)
    assert np.degrees(np.arccos(np.clip((to_surface * rays).sum(-1), -1, 1)))[ours_covered].max() < 1e-3


# pyrender in a process of its own: its OffscreenRenderer ends by terminating the EGL display
# (eglTerminate), which leaves the GL objects made before it on this process's context unusable.
PYRENDER_DEPTH = """
import sys
import numpy as np, pyrender, trimesh
mesh_path, pose_path, yfov, aspect, width, height, out = sys.argv[1:]
scene = pyrender.Scene()
scene.add(pyrender.Mesh.from_trimesh(trimesh.load(mesh_path, process=False), smooth=False))
scene.add(pyrender.PerspectiveCamera(yfov=float(yfov), aspectRatio=float(aspect), znear=0.05, zfar=20.0),
          pose=np.load(pose_path))
offscreen = pyrender.OffscreenRenderer(int(width), int(height))
np.save(out, offscreen.render(scene, flags=pyrender.RenderFlags.DEPTH_ONLY))
offscreen.delete()
"""


def pyrender_depth(folder: Path, mesh_path: Path, camera: Camera) -> np.ndarray:
    """pyrender's depth image of the mesh at ``mesh_path`` seen by ``camera``."""
    np.save(folder / "pose.npy", np.linalg.inv(camera.view_matrix()))
    subprocess.run([sys.executable, "-c", PYRENDER_DEPTH, str(mesh_path), str(folder / "pose.npy"),
                    repr(math.radians(camera.fov_y)), repr(camera.aspect), str(camera.width), str(camera.height),
                    str(folder / "depth.npy")], check=True, env={**os.environ, "PYOPENGL_PLATFORM": "egl"})
    return np.load(folder / "depth.npy")


def interior(mask: np.ndarray) -> np.ndarray:
    """Pixels of ``mask`` whose four neighbours are in it too."""
    pad = np.pad(mask, 1)
    return mask & pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]


@pytest.mark.parametrize("sampler", ["brdf", "env", "mis", "fs-product"])
def test_a_large_m_is_rendered_whole(gl_ctx, sampler):
    """M = 2048 in one lighting pass runs past llvmpipe's 65535 loop iterations a shader
    invocation, which it cuts without a word (the furnace came out 9% dark, at M = 4096 at
    half its radiance): random pixel samplers take M in passes of at most MAX_PASS_SPP."""
    from fsgl.defaults import MAX_PASS_SPP
    from fsgl.pass_plan import pass_split
    from fsgl.settings import RenderSettings

    assert pass_split(RenderSettings(sampler, 4096).checked()) == (MAX_PASS_SPP, 4096 // MAX_PASS_SPP)
    assert pass_split(RenderSettings(sampler, 300).checked()) == (150, 2)
    assert pass_split(RenderSettings("fs", 1024).checked()) == (1024, 1)  # one grid's quadrature
    renderer = Renderer(furnace_scene(flat_shaded(trimesh.creation.icosphere(subdivisions=2))), gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    image = renderer.render(sampler, spp=2048, aa=1)
    renderer.release()
    np.testing.assert_allclose(image[covered].mean(axis=0), [0.7, 0.25, 0.6], rtol=2e-3)


def test_empty_scene_shows_only_the_environment(gl_ctx):
    scene = Scene(Camera(**SMALL), Environment(constant=(0.25, 0.5, 1.0)))
    image = Renderer(scene, gl_ctx).render("reference", spp=64)
    np.testing.assert_allclose(image, np.broadcast_to([0.25, 0.5, 1.0], image.shape), rtol=1e-6)


def test_black_environment_gives_black_not_nan(gl_ctx):
    scene = furnace_scene(trimesh.creation.icosphere(subdivisions=2), radiance=(0.0, 0.0, 0.0))
    with pytest.warns(UserWarning, match="black"):
        renderer = Renderer(scene, gl_ctx)
    for sampler in ("brdf", "reference"):
        image = renderer.render(sampler, spp=64)
        assert np.isfinite(image).all() and image.max() == 0.0
    renderer.release()


def test_jittered_gbuffer_samples_the_jittered_rays(gl_ctx):
    scene = load_scene(DEFAULT_SCENE).with_overrides(width=80, height=60)
    renderer = Renderer(scene, gl_ctx)
    camera = scene.camera
    for jitter in [(0.0, 0.0), (0.37, -0.21), (-0.5, 0.45)]:
        gbuffer = renderer.gbuffer_pass.render(camera, jitter)
        position = gbuffer.read("position")
        gbuffer.release()
        covered = position[..., 3] > 0
        to_surface = position[..., :3] - np.asarray(camera.eye)
        to_surface /= np.linalg.norm(to_surface, axis=-1, keepdims=True)
        cos = (to_surface * camera.ray_directions(jitter)).sum(-1)[covered]
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 1e-3
    renderer.release()


def test_box_filter_reference_converges_to_the_same_mean(gl_ctx):
    scene = furnace_scene(trimesh.creation.icosphere(subdivisions=3))
    renderer = Renderer(scene, gl_ctx)
    centre = renderer.render("reference", spp=256, pixel_filter="center")
    box = renderer.render("reference", spp=256, pixel_filter="box")
    renderer.release()
    # Same total light over the image; only edge pixels differ (antialiased silhouettes).
    assert box.mean() == pytest.approx(centre.mean(), rel=5e-3)
    assert np.abs(box - centre).max() > 0.01
