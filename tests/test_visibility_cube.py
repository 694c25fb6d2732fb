"""`cube` visibility (fsgl/visibility/cube.py, glsl/visibility/cube.glsl) on the headless context.

What is particular to the mode: the atlas layout and its limits, reference points of
flat objects, the peeled layers, thin walls of several thicknesses and angles against
`exact`. The checks common to every mode (an unoccluded point sees everything, a point
under a closed box sees nothing, agreement with `exact` on the default scene) are in
tests/test_visibility.py. Ray-level tests ask the cube maps and the BVH through the same
kernel (conftest.shadow_queries).
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import trimesh

from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader
from fsgl.mesh import Mesh, from_trimesh_geometry
from fsgl.metrics import relative_mse
from fsgl.renderer import Renderer
from fsgl.resources import GLSL_DIR
from fsgl.scene import Camera, Environment, Scene, SceneObject, object_matrix
from fsgl.visibility import cube as cube_module
from fsgl.visibility.cube import AtlasLayout, DistanceCube

from conftest import flat_shaded, shadow_queries

SMALL = dict(width=64, height=48)
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def quad(size: float = 1.0, y: float = 0.0) -> Mesh:
    s = size / 2
    vertices = np.array([[-s, y, -s], [s, y, -s], [s, y, s], [-s, y, s]], np.float32)
    return Mesh.create(vertices, np.array([[0, 2, 1], [0, 3, 2]]))


def mesh_of(shape: trimesh.Trimesh) -> Mesh:
    return from_trimesh_geometry(flat_shaded(shape))


def constant_scene(objects: tuple[SceneObject, ...], camera: Camera, radiance=(1.0, 0.5, 2.0)) -> Scene:
    return Scene(camera, Environment(constant=radiance), objects)


# -- constants and layout -------------------------------------------------------------------------
def test_glsl_constants_match_the_module():
    text = (GLSL_DIR / "visibility" / "cube.glsl").read_text()
    assert int(re.search(r"#define CUBE_RECORD (\d+)", text).group(1)) == cube_module.RECORD_VEC4S
    assert float(re.search(r"CUBE_NO_SURFACE = ([0-9.e+]+);", text).group(1)) == cube_module.NO_SURFACE
    assert len(cube_module.CUBE_LAYER_UNITS) == cube_module.LAYERS  # a texture unit per peeled layer


def test_atlas_halves_the_faces_to_fit_and_refuses_beyond():
    layout = AtlasLayout.fit(4, 256, 16384)
    assert layout.face_size == 256 and layout.size == (4 * 3 * 258, 2 * 258)
    with pytest.warns(UserWarning, match="using 128 texels"):
        small = AtlasLayout.fit(4, 256, 1024)  # 2 x 2 blocks of 3 x 2 tiles of 130 texels
    assert small.face_size == 128 and small.size == (2 * 3 * 130, 2 * 2 * 130)
    with pytest.raises(FsglError, match="too many") as error:
        AtlasLayout.fit(100_000, 256, 1024)
    assert "\n" not in str(error.value)
    with pytest.raises(FsglError, match="face size"):
        AtlasLayout.fit(1, 3, 16384)


def test_flat_objects_get_a_reference_point_off_their_plane():
    ground = cube_module.CubePlacement.of(quad(48.0).vertices)
    assert ground.flat
    # c lies below the plane by more than the half extent: the quad fits one cube face.
    assert ground.centre[1] < -24.0 and abs(ground.centre[0]) < 1e-9 and abs(ground.centre[2]) < 1e-9
    up = ground.rotation @ np.array([0.0, 1.0, 0.0])
    assert abs(abs(up[1]) - 1.0) < 1e-9  # the plane's normal is the cube's y axis
    sphere = cube_module.CubePlacement.of(trimesh.creation.icosphere(radius=0.5).vertices + [1.0, 2.0, 3.0])
    assert not sphere.flat and np.allclose(sphere.centre, [1.0, 2.0, 3.0], atol=1e-6)


def test_build_restores_framebuffer_and_viewport(gl_ctx):
    scene = constant_scene((SceneObject(mesh_of(trimesh.creation.box()), name="box"),), Camera(**SMALL))
    renderer = Renderer(scene, gl_ctx)
    target = gl_ctx.framebuffer([gl_ctx.texture((16, 8), 4, dtype="f4")])
    target.use()
    gl_ctx.viewport = (1, 2, 7, 5)
    structure = DistanceCube.build(gl_ctx, renderer.loader, renderer.geometry)
    assert gl_ctx.fbo is target and gl_ctx.viewport == (1, 2, 7, 5)
    structure.release()
    target.release()
    renderer.release()


def test_layers_are_peeled_in_order_and_a_sphere_has_one(gl_ctx):
    sphere = SceneObject(mesh_of(trimesh.creation.icosphere(subdivisions=4, radius=0.5)), name="sphere")
    torus = SceneObject(mesh_of(trimesh.creation.torus(major_radius=1.0, minor_radius=0.25)),
                        matrix=object_matrix((3.0, 0.0, 0.0), (90.0, 0.0, 0.0), 1.0), name="torus")
    geometry = SceneGeometry.from_scene(constant_scene((sphere, torus), Camera(**SMALL)))
    structure = DistanceCube.build(gl_ctx, ShaderLoader(gl_ctx), geometry, face_size=64)
    layers = structure.layers()
    structure.release()
    tile = structure.layout.tile
    sphere_block = layers[:2 * tile, :3 * tile]
    # From its centre a sphere is one layer at its radius (the mesh is inscribed).
    assert np.all(sphere_block[..., 0] <= 0.5 + 1e-5) and np.all(sphere_block[..., 0] > 0.49)
    assert np.all(sphere_block[..., 1:] == cube_module.NO_SURFACE)
    torus_block = layers[:2 * tile, 3 * tile:6 * tile]
    assert np.all(np.diff(torus_block, axis=-1) >= 0)  # nearer layers first
    present = torus_block < cube_module.NO_SURFACE
    assert present[..., 1].any() and (present[..., 0] >= present[..., 1]).all()  # a layer only below one
    # From the torus's centre (in its hole) the tube is crossed twice, at R - r and R + r.
    assert torus_block[..., 0][present[..., 0]].min() == pytest.approx(0.75, abs=0.01)
    assert torus_block[..., 1][present[..., 1]].max() == pytest.approx(1.25, abs=0.01)


# -- thin walls (tests/test_visibility.py has the checks common to every mode) -------------------
def wall_scene(thickness: float, yaw: float) -> Scene:
    """The ground and a 1.2 x 1 wall standing on it, turned by ``yaw`` degrees."""
    ground = SceneObject(quad(8.0), name="ground", albedo=(0.6, 0.6, 0.6))
    if thickness > 0:
        wall_mesh = mesh_of(trimesh.creation.box(extents=(1.2, 1.0, thickness)))
    else:  # a single quad, zero thickness
        v = np.array([[-0.6, -0.5, 0], [0.6, -0.5, 0], [0.6, 0.5, 0], [-0.6, 0.5, 0]], np.float32)
        wall_mesh = Mesh.create(v, np.array([[0, 1, 2], [0, 2, 3]]))
    wall = SceneObject(wall_mesh, matrix=object_matrix((0.2, 0.5, 0.0), (0.0, yaw, 0.0), 1.0), name="wall")
    camera = Camera(eye=(1.5, 2.2, 3.0), target=(0.0, 0.3, 0.0), fov_y=45.0, **SMALL)
    return constant_scene((ground, wall), camera, radiance=(1.0, 1.0, 1.0))


@pytest.mark.parametrize("thickness, yaw", [(0.01, 0.0), (0.0, 30.0), (0.004, 73.0)])
def test_rays_through_a_thin_wall_are_blocked(gl_ctx, rng, thickness, yaw):
    """Rays from the ground on one side to random points of the wall's inner 90% are
    blocked at any angle (all but at most 1 in 1000); rays that pass beside or above it are not."""
    scene = wall_scene(thickness, yaw)
    matrix = scene.objects[1].matrix
    count = 4000
    uv = (rng.random((count, 2)) - 0.5) * 0.9
    on_wall = np.stack([uv[:, 0] * 1.2, uv[:, 1] * 1.0, np.zeros(count)], axis=1) @ matrix[:3, :3].T + matrix[:3, 3]
    normal, along = matrix[:3, :3] @ np.array([0.0, 0.0, 1.0]), matrix[:3, :3] @ np.array([1.0, 0.0, 0.0])
    side = np.where(rng.random(count) < 0.5, 1.0, -1.0)[:, None]
    # From the ground 0.3 to 2.5 off the wall's plane, up to 3 along it: rays down to ~6°
    # from the wall's plane.
    start = (on_wall + side * normal * rng.uniform(0.3, 2.5, (count, 1))
             + along * rng.uniform(-3.0, 3.0, (count, 1)))
    start[:, 1] = 1e-3  # just above the ground
    toward = on_wall - start
    # Rays from these very origins (a zero normal: no offset off the ground).
    no_offset = np.zeros_like(start)
    renderer = Renderer(scene, gl_ctx)
    try:
        cube, exact = (shadow_queries(renderer, mode, start, no_offset, toward) for mode in ("cube", "exact"))
        assert exact.all()
        # The impostor's search can miss a zero-thickness wall for a rare march jitter: 2 of
        # 68000 rays over 17 jitter streams. More than 1 in 1000 is a regression.
        assert (~cube).sum() <= count // 1000, f"{(~cube).sum()} of {count} rays passed through the wall"
        # Aimed beyond the wall's edges (by 5% of its size) or over its top: free.
        beyond = np.stack([np.sign(uv[:, 0]) * 0.66, uv[:, 1] * 1.0 + 0.55 * (np.abs(uv[:, 1]) > 0.3),
                           np.zeros(count)], axis=1)
        past = beyond @ matrix[:3, :3].T + matrix[:3, 3]
        cube, exact = (shadow_queries(renderer, mode, start, no_offset, past - start) for mode in ("cube", "exact"))
        assert not exact.any() and not cube.any()
    finally:
        renderer.release()


@pytest.mark.parametrize("thickness, yaw", [(0.02, 0.0), (0.0, 30.0)])
def test_thin_wall_casts_a_shadow_like_exact(gl_ctx, thickness, yaw):
    scene = wall_scene(thickness, yaw)
    renderer = Renderer(scene, gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    exact = renderer.render("reference", spp=128, visibility="exact")
    cube = renderer.render("reference", spp=128, visibility="cube")
    renderer.release()
    lum_exact, lum_cube = exact @ LUMINANCE, cube @ LUMINANCE
    shadowed = covered & (lum_exact < 0.45)  # the ground's unshadowed value is 0.6
    assert shadowed.sum() > 100  # the wall does cast a shadow
    assert lum_cube[shadowed].mean() == pytest.approx(lum_exact[shadowed].mean(), rel=0.01)
    assert relative_mse(cube, exact, covered) < 1e-4


def test_empty_scene_is_unoccluded(gl_ctx):
    scene = Scene(Camera(**SMALL), Environment(constant=(0.25, 0.5, 1.0)))
    renderer = Renderer(scene, gl_ctx)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        image = renderer.render("brdf", spp=4, visibility="cube")
    renderer.release()
    np.testing.assert_allclose(image, np.broadcast_to([0.25, 0.5, 1.0], image.shape), rtol=1e-6)

