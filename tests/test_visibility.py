"""The visibility modes (fsgl/visibility/): exact answers where they exist, and the fast
modes' agreement with `exact` on the default scene within the measured error
(tools/bench_visibility.py; docs/guide/visibility.md and benchmarks.md)."""

from __future__ import annotations

from dataclasses import replace

import moderngl
import numpy as np
import pytest
import trimesh

from fsgl.errors import FsglError
from fsgl.mesh import Mesh, from_trimesh_geometry
from fsgl.metrics import changed_fraction, relative_mse
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene
from fsgl.visibility import MODES as VISIBILITY_MODES

from conftest import flat_shaded, shadow_queries

MODES = list(VISIBILITY_MODES)
FAST_MODES = [mode for mode in MODES if mode != "exact"]


def quad(corners: list[list[float]]) -> Mesh:
    return Mesh.create(np.array(corners, float), np.array([[0, 1, 2], [0, 2, 3]]), source="quad")


GROUND = quad([[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]])


# -- exact answers ---------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("shape", ["box", "icosphere"])
def test_an_unoccluded_point_sees_everything(gl_ctx, mode, shape):
    """White furnace: a lone convex object under a constant sky is lit by its whole
    hemisphere, so every pixel is albedo x L exactly, whatever the samples."""
    mesh = trimesh.creation.box() if shape == "box" else trimesh.creation.icosphere(subdivisions=2)
    camera = Camera(eye=(0.3, 1.0, 3.0), target=(0, 0, 0), fov_y=45.0, width=48, height=36)
    obj = SceneObject(from_trimesh_geometry(flat_shaded(mesh)), albedo=(0.7, 0.5, 0.3), name=shape)
    renderer = Renderer(Scene(camera, Environment(constant=(1.0, 0.5, 2.0)), (obj,)), gl_ctx)
    try:
        covered = renderer.gbuffer().read("position")[..., 3] > 0
        image = renderer.render("brdf", spp=32, visibility=mode, aa=1)
    finally:
        renderer.release()
    assert covered.sum() > 200
    np.testing.assert_allclose(image[covered], np.broadcast_to([0.7, 0.25, 0.6], image[covered].shape), rtol=1e-3)


@pytest.mark.parametrize("mode", MODES)
def test_a_point_under_a_closed_box_sees_nothing(gl_ctx, mode):
    """The camera inside a closed box on the ground: every point it sees is enclosed."""
    box = trimesh.creation.box(extents=(2.0, 1.0, 2.0))
    box.apply_translation((0.0, 0.45, 0.0))  # from y = -0.05 (below the ground) to 0.95
    camera = Camera(eye=(0.0, 0.7, 0.6), target=(0.0, 0.0, -0.4), fov_y=60.0, width=48, height=36)
    objects = (SceneObject(GROUND, name="ground"), SceneObject(from_trimesh_geometry(box), name="box"))
    renderer = Renderer(Scene(camera, Environment(constant=(1.0, 1.0, 1.0)), objects), gl_ctx)
    try:
        position = renderer.gbuffer().read("position")
        image = renderer.render("brdf", spp=32, visibility=mode, aa=1)
    finally:
        renderer.release()
    assert (position[..., 3] > 0).all()
    floor = np.abs(position[..., 1]) < 1e-4
    assert floor.sum() > 500
    assert image[floor].max() == 0.0
    if mode != "cube":  # cube leaks a little at the inner corners of the walls (docs/guide/visibility.md)
        assert image.max() == 0.0


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("tilt", [0.0, 23.0])
def test_a_thin_wall_casts_a_shadow(gl_ctx, mode, tilt):
    """A wall of zero thickness (one quad, thinner than any voxel), turned off the grid
    axes: every ray from the ground through it is blocked, every ray over it is not."""
    rng = np.random.default_rng(7)
    angle = np.radians(31.0)  # the wall's direction in the ground plane
    along = np.array([np.cos(angle), 0.0, np.sin(angle)])
    across = np.array([-np.sin(angle), 0.0, np.cos(angle)])
    up = np.cos(np.radians(tilt)) * np.array([0.0, 1.0, 0.0]) + np.sin(np.radians(tilt)) * across
    height = 1.0
    corners = [c * along * 1.5 + h * up * height for c, h in ((-1, 0), (1, 0), (1, 1), (-1, 1))]
    camera = Camera(eye=(0.0, 2.0, 4.0), target=(0.0, 0.0, 0.0), width=16, height=12)
    objects = (SceneObject(GROUND, name="ground"), SceneObject(quad(corners), name="wall"))
    renderer = Renderer(Scene(camera, Environment(constant=(1.0, 1.0, 1.0)), objects), gl_ctx)
    try:
        n = 2000
        # Ground points 0.3 to 2 units in front of the wall, away from its ends.
        origins = (rng.uniform(-1.0, 1.0, n)[:, None] * along
                   + rng.uniform(0.3, 2.0, n)[:, None] * across)
        # Through the wall: toward points of its inside, away from its edges.
        targets = (rng.uniform(-1.2, 1.2, n)[:, None] * along + rng.uniform(0.1, 0.9, n)[:, None] * up * height)
        # Over the wall: toward points well above its top edge.
        above = (rng.uniform(-1.2, 1.2, n)[:, None] * along + rng.uniform(1.15, 1.6, n)[:, None] * up * height)
        normals = np.broadcast_to([0.0, 1.0, 0.0], (n, 3))
        through = shadow_queries(renderer, mode, origins, normals, targets - origins)
        over = shadow_queries(renderer, mode, origins, normals, above - origins)
    finally:
        renderer.release()
    assert through.all(), f"{(~through).sum()} of {n} rays leaked through the wall"
    assert not over.any(), f"{over.sum()} of {n} rays over the wall were blocked"


@pytest.mark.parametrize("mode", MODES)
def test_passes_set_their_own_gl_state(gl_ctx, mode):
    """Blending, culling and depth testing left on by other code on the context (pyrender
    does that) change nothing: every pass, building included, sets its own state."""
    scene = load_scene(DEFAULT_SCENE).with_overrides(width=32, height=24)

    def render() -> np.ndarray:
        renderer = Renderer(scene, gl_ctx)
        try:
            return renderer.render("fs", 8, visibility=mode)
        finally:
            renderer.release()
    clean = render()
    gl_ctx.enable(moderngl.BLEND | moderngl.CULL_FACE | moderngl.DEPTH_TEST)
    try:
        assert np.array_equal(render(), clean)
    finally:
        gl_ctx.enable_only(moderngl.NOTHING)


def test_voxel_resolution_is_checked(gl_ctx):
    camera = Camera(width=8, height=6)
    renderer = Renderer(Scene(camera, Environment(constant=(1.0, 1.0, 1.0)), (SceneObject(GROUND),)), gl_ctx,
                        voxel_resolution=0)
    try:
        with pytest.raises(FsglError, match="voxel resolution must be a whole number"):
            renderer.render("brdf", spp=1, visibility="voxel")
    finally:
        renderer.release()


# -- agreement with exact ------------------------------------------------------------------------
# Measured at 96x72 with mis, M = 32, seed 0 (the same samples in both, so the
# difference is visibility alone; tools/bench_visibility.py, docs/guide/visibility.md and benchmarks.md):
# voxel 1.33e-2 and 6.3% of pixels changed by more than 5%, cube 1.14e-2 and 0.8%. One
# seed's cube error is a heavy-tailed draw (0.8e-2 to 1.7e-2 over seeds 0-5, the sun's
# shadow edges): the test takes the mean over AGREEMENT_SEEDS.
AGREEMENT = {"voxel": {"relative_mse": 0.02, "changed": 0.09},
             "cube": {"relative_mse": 0.015, "changed": 0.012}}
AGREEMENT_SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def default_scene_exact(gl_ctx):
    scene = load_scene(DEFAULT_SCENE)
    scene = replace(scene, camera=replace(scene.camera, width=96, height=72))
    renderer = Renderer(scene, gl_ctx)
    yield renderer, [renderer.render("mis", 32, seed=seed) for seed in AGREEMENT_SEEDS]
    renderer.release()


@pytest.mark.parametrize("mode", FAST_MODES)
def test_fast_modes_agree_with_exact_on_the_default_scene(default_scene_exact, mode):
    renderer, exact = default_scene_exact
    images = [renderer.render("mis", 32, seed=seed, visibility=mode) for seed in AGREEMENT_SEEDS]
    assert np.mean([relative_mse(i, e) for i, e in zip(images, exact)]) < AGREEMENT[mode]["relative_mse"]
    assert np.mean([changed_fraction(i, e) for i, e in zip(images, exact)]) < AGREEMENT[mode]["changed"]


# -- the voxel pyramid -----------------------------------------------------------------------------
def test_voxels_cover_every_surface_point_and_the_pyramid_is_their_or(gl_ctx):
    """Conservative voxelisation: the voxel around any point of any triangle is marked;
    each pyramid level is the OR of its eight children (checked against numpy)."""
    rng = np.random.default_rng(3)
    knot = load_scene(DEFAULT_SCENE).objects[1]
    tilted = trimesh.creation.box(extents=(0.02, 0.6, 0.5))  # thinner than a voxel at 64
    tilted.apply_transform(trimesh.transformations.euler_matrix(0.3, 0.7, 0.2))
    objects = (knot, SceneObject(from_trimesh_geometry(tilted)))
    renderer = Renderer(Scene(Camera(width=8, height=6), Environment(constant=(1.0, 1.0, 1.0)), objects),
                        gl_ctx, voxel_resolution=64)
    try:
        grid = renderer.visibility_structure("voxel")
        layout, level0 = grid.layout, grid.occupancy(0)
        triangles = renderer.geometry.triangles.astype(np.float64)
        a, b = rng.random((2, len(triangles), 8))
        flip = a + b > 1
        a, b = np.where(flip, 1 - a, a), np.where(flip, 1 - b, b)
        points = (triangles[:, None, 0] + a[..., None] * (triangles[:, None, 1] - triangles[:, None, 0])
                  + b[..., None] * (triangles[:, None, 2] - triangles[:, None, 0])).reshape(-1, 3)
        cells = np.floor((points - np.asarray(layout.origin)) / layout.size).astype(int)
        assert level0[cells[:, 0], cells[:, 1], cells[:, 2]].all()
        assert level0.mean() < 0.2  # and not everything is marked
        below = level0
        for level in range(1, layout.levels):
            dims = grid.occupancy(level).shape
            padded = np.zeros([2 * d for d in dims], bool)
            padded[:below.shape[0], :below.shape[1], :below.shape[2]] = below
            below = padded.reshape(dims[0], 2, dims[1], 2, dims[2], 2).any(axis=(1, 3, 5))
            assert (grid.occupancy(level) == below).all(), f"level {level}"
        assert below.shape == (1, 1, 1) and below.all()
    finally:
        renderer.release()
