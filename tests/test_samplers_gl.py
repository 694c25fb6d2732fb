"""Every sampler in the renderer: furnace (exact or unbiased), numpy twins of whole pixels,
convergence to `reference`, and a dark hemisphere that gives 0, never NaN."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from conftest import flat_shaded
from fsgl.envmap import EnvironmentMap
from fsgl.mesh import Mesh
from fsgl.pass_plan import grid_shift
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR
from fsgl.sampling import SAMPLERS
from fsgl.sampling.pixel import PixelEstimator, ShadingPoint
from fsgl.scene import Camera, Environment, Scene, SceneObject
from test_gl_render import furnace_scene

EXACT = ["brdf", "resample", "fs", "fs-serpentine"]  # importance ∝ integrand in a furnace
ALBEDO, RADIANCE = np.array([0.7, 0.5, 0.3]), np.array([1.0, 0.5, 2.0])


@pytest.fixture(scope="module")
def furnace(gl_ctx):
    scene = furnace_scene(flat_shaded(trimesh.creation.icosphere(subdivisions=2)))
    scene = scene.with_overrides(width=96, height=72)
    renderer = Renderer(scene, gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    yield renderer, covered
    renderer.release()


@pytest.mark.parametrize("sampler", EXACT)
@pytest.mark.parametrize("spp", [1, 5, 32])
def test_furnace_is_exact_where_importance_is_proportional(furnace, sampler, spp):
    renderer, covered = furnace
    image = renderer.render(sampler, spp=spp, grid=(16, 64), seed=3, pixel_filter="center", aa=1)
    np.testing.assert_allclose(image[covered], np.broadcast_to(ALBEDO * RADIANCE, image[covered].shape),
                               rtol=1e-3)


# Samples and seeds sized so that 1e-3 is at least 3 standard errors of the image mean.
@pytest.mark.parametrize("sampler, spp, seeds", [("dither", 512, 16), ("env", 256, 32), ("mis", 256, 32),
                                                ("fs-mis", 256, 32), ("fs-product", 256, 32)])
def test_furnace_is_unbiased_over_seeds(furnace, sampler, spp, seeds):
    renderer, covered = furnace
    images = np.stack([renderer.render(sampler, spp=spp, seed=s, pixel_filter="center", aa=1)[covered] for s in range(seeds)])
    expected = ALBEDO * RADIANCE
    mean = images.mean(axis=(0, 1))
    assert np.all(images.std(axis=(0, 1)) / np.sqrt(images.shape[0] * images.shape[1]) < expected * 1e-3 / 3)
    np.testing.assert_allclose(mean, expected, rtol=1e-3)
    # Per pixel: a t-test of each mean over seeds, Bonferroni-corrected for the number of
    # pixel channels, at a 1% family-wise false-alarm rate.
    from scipy.stats import t as student_t
    per_pixel = images.mean(axis=0)
    standard_error = images.std(axis=0, ddof=1) / np.sqrt(seeds) + 1e-9
    limit = student_t.ppf(1 - 0.01 / (2 * per_pixel.size), df=seeds - 1)
    assert np.all(np.abs(per_pixel - expected) <= limit * standard_error)


@pytest.mark.parametrize("sampler", ["fs-mis", "fs-product"])
@pytest.mark.parametrize("spp", [1, 2, 3])
def test_systematic_samplers_at_the_smallest_m_are_unbiased(furnace, sampler, spp):
    # fs-mis at M = 1: no grid sample at all (k = 1), M = 2 and 3: one and two; fs-product:
    # one, two and three thresholds along its serpentine. 8 seeds, 1% of the mean.
    renderer, covered = furnace
    images = np.stack([renderer.render(sampler, spp=spp, seed=s, pixel_filter="center", aa=1)[covered] for s in range(8)])
    assert np.isfinite(images).all()
    np.testing.assert_allclose(images.mean(axis=(0, 1)), ALBEDO * RADIANCE, rtol=1e-2)


def ground_scene(env_path, width=24, height=18) -> Scene:
    """A lone quad: every direction above it is unoccluded, so v = 1 exactly."""
    quad = Mesh.create(np.array([[-4, 0, -4], [4, 0, -4], [4, 0, 4], [-4, 0, 4]], float),
                       np.array([[0, 2, 1], [0, 3, 2]]), source="quad")
    camera = Camera(eye=(0.0, 1.0, 1.5), target=(0.0, 0.0, -0.5), width=width, height=height)
    return Scene(camera, Environment(path=env_path), (SceneObject(quad, albedo=(0.6, 0.5, 0.4), name="quad"),))


@pytest.mark.parametrize("sampler", list(SAMPLERS))
@pytest.mark.parametrize("frame", [0, 3])
def test_pixels_match_their_numpy_twin(gl_ctx, sampler, frame):
    # A smooth map: at the clear sky's sun edge (1.8e4 within a texel) the GPU's float32
    # acos/atan move a grid point's lookup by ~0.3% of a deterministic sample's value.
    # Frame 3 (as `fsgl view` accumulates): later random streams, a shifted grid.
    assert_twin_agrees(gl_ctx, sampler, (16, 64), frame)


@pytest.mark.parametrize("env", ["clear_sky", "interior"])
@pytest.mark.parametrize("sampler", ["env", "fs-product"])
def test_a_sampled_points_radiance_is_read_where_its_density_was(gl_ctx, env, sampler):
    # On maps with a sun or lamps (a texel to the next: 1e4), samples that env's tables
    # choose take their radiance from the texels whose density chose them (EnvPoint in
    # glsl/lighting/env_sampling.glsl). Read again from the direction through float32
    # atan/acos it landed up to a fraction of a texel away: 4e-4 to 2e-3 off the twin.
    assert_twin_agrees(gl_ctx, sampler, (16, 64), 0, env, max_error=3e-5)


def assert_twin_agrees(gl_ctx, sampler: str, grid: tuple[int, int], frame: int, env: str = "overcast",
                       max_error: float | None = None) -> None:
    """60 pixels of a lit quad: the GLSL render against the numpy twin, M = 32; with
    ``max_error``, every pixel within it."""
    scene = ground_scene(ASSETS_DIR / "env" / f"{env}.exr")
    renderer = Renderer(scene, gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    image = renderer.render(sampler, spp=32, grid=grid, seed=11, frame=frame, pixel_filter="center", aa=1)
    renderer.release()
    rows, cols = np.nonzero(covered)
    pick = np.random.default_rng(0).choice(len(rows), 60, replace=False)
    pixels = list(zip(rows[pick], cols[pick]))
    errors = twin_errors(scene, image, sampler, pixels, [np.array([0.0, 1.0, 0.0])] * len(pixels), grid, 11, frame)
    # float32 directions and lookups on the GPU vs float64 here: the same cells, estimates
    # equal to float precision; a near-tie in a grid decision may flip a rare pixel.
    assert np.median(errors) < 2e-5
    assert np.mean(errors < 1e-4) >= 0.95
    if max_error is not None:
        assert errors.max() < max_error, f"largest relative difference {errors.max():.2e}"


def twin_errors(scene: Scene, image: np.ndarray, sampler: str, pixels: list[tuple[int, int]],
                normals: list[np.ndarray], grid: tuple[int, int], seed: int, frame: int) -> np.ndarray:
    """Per (row, column) pixel of a render at M = 32: the largest channel difference from
    the numpy twin's estimate with that pixel's unit normal, over the twin's largest channel."""
    twin = PixelEstimator(EnvironmentMap.load(scene.environment))
    albedo = np.array(scene.objects[0].albedo)
    errors = []
    for (j, i), normal in zip(pixels, normals):
        point = ShadingPoint(normal, albedo, (int(i), int(j)))
        ours = twin.estimate(sampler, point, 32, grid, seed=seed, pass_index=frame, grid_shift=grid_shift(frame))
        errors.append(np.abs(image[j, i] - ours).max() / max(ours.max(), 1e-6))
    return np.array(errors)


def test_dark_hemisphere_gives_zero_not_nan(gl_ctx, tmp_path):
    from fsgl.image_io import write_image
    rgb = np.zeros((32, 64, 3), np.float32)
    rgb[16:] = 1.0  # only the lower hemisphere is lit; the quad faces up
    write_image(tmp_path / "below.exr", rgb)
    scene = ground_scene(tmp_path / "below.exr")
    renderer = Renderer(scene, gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    for sampler in SAMPLERS:
        image = renderer.render(sampler, spp=32, pixel_filter="center", aa=1)  # `covered` is the centres'
        assert np.isfinite(image).all()
        # The row v = 0.5 is lit and the bilinear lookup reaches a little above the horizon.
        assert image[covered].max() < 0.02, sampler
    renderer.release()
