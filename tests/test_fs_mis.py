"""`fs-mis` (fsgl/sampling/fs_mis.py) and `fs-product` (fsgl/sampling/fs_product.py):
unbiased under a map with a sun, and their error on a flat ground is noise, not the shared
pattern of the deterministic diffusion samplers.
(Its GLSL twin, flags and furnace: test_samplers_gl.py and test_registry.py.)"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.scene import load_scene
from fsgl.envmap import EnvironmentMap
from fsgl.materials import Conductor
from fsgl.sampling.fs_mis import GLOSSY_FLOOR, cell_importance, scan_grid
from fsgl.sampling.shading import EnvironmentSampling, PixelPass, ShadingPoint
from test_samplers_gl import assert_twin_agrees, ground_scene

# Under pytest-xdist (the README's test command) one worker runs this whole module:
# its tests share the module's 4096-spp references.
pytestmark = pytest.mark.xdist_group("test_fs_mis")

SEEDS = 16


@pytest.fixture(scope="module")
def sun(gl_ctx):
    """The default scene at 48x36 under the clear sky, its covered pixels and the mean of
    its 4096-sample reference over them (rendered once for both samplers)."""
    base = load_scene(DEFAULT_SCENE)
    scene = base.with_overrides(width=48, height=36, environment=replace(
        base.environment, path=ASSETS_DIR / "env" / "clear_sky.exr"))
    renderer = Renderer(scene, gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    reference = renderer.render("reference", spp=4096, pixel_filter="center")[covered].mean(axis=0)
    yield renderer, covered, reference
    renderer.release()


@pytest.mark.parametrize("sampler", ["fs-mis", "fs-product"])
def test_mean_over_seeds_equals_the_reference_under_a_sun(sun, sampler):
    renderer, covered, reference = sun
    means = np.stack([renderer.render(sampler, spp=32, seed=s)[covered].mean(axis=0) for s in range(SEEDS)])
    standard_error = means.std(axis=0, ddof=1) / np.sqrt(SEEDS)
    assert np.all(np.abs(means.mean(axis=0) - reference) <= 3 * standard_error + 1e-4 * reference), (
        means.mean(axis=0), reference, standard_error)


@pytest.fixture(scope="module")
def floor(gl_ctx):
    """A lone quad under the clear sky at 64x48, its covered pixels and its 4096-sample
    reference (rendered once for the three samplers)."""
    renderer = Renderer(ground_scene(ASSETS_DIR / "env" / "clear_sky.exr", width=64, height=48), gl_ctx)
    covered = renderer.gbuffer().read("position")[..., 3] > 0
    yield renderer, covered, renderer.render("reference", spp=4096, pixel_filter="center")
    renderer.release()


def floor_error(floor, sampler: str) -> tuple[float, float]:
    """Mean over a lone quad's pixels and channels of render − reference under the clear
    sky, and the standard error of that mean if the pixels' errors were independent noise."""
    renderer, covered, reference = floor
    error = (renderer.render(sampler, spp=32, seed=5) - reference)[covered]
    return float(error.mean()), float(error.std(ddof=1) / np.sqrt(error.size))


@pytest.mark.parametrize("sampler, structured", [("fs-mis", False), ("fs-product", False), ("fs-serpentine", True)])
def test_the_floor_error_has_no_shared_pattern(floor, sampler, structured):
    # Every floor pixel has the same normal: a deterministic sampler makes the same
    # choices in each, so its error is one bias (fs-serpentine: measured 369 standard
    # errors); fs-mis draws a new start and jitter per pixel, so its floor error averages
    # out (measured 0.8 standard errors).
    mean, standard_error = floor_error(floor, sampler)
    if structured:
        assert abs(mean) > 30 * standard_error, (mean, standard_error)
    else:
        assert abs(mean) < 3 * standard_error, (mean, standard_error)


def test_scan_grid_is_four_by_four_paper_cells_and_at_least_one():
    assert scan_grid((16, 64)) == (4, 16)
    assert scan_grid((32, 128)) == (8, 32)
    assert scan_grid((6, 9)) == (1, 2)
    assert scan_grid((2, 3)) == (1, 1)


@pytest.mark.parametrize("grid", [(8, 24), (3, 2)])
def test_the_numpy_twin_agrees_on_other_grids(gl_ctx, grid):
    # (8, 24): a 2 x 6 scan; (3, 2): a single cell, every grid sample in it.
    assert_twin_agrees(gl_ctx, "fs-mis", grid, frame=1)


def test_every_cell_of_a_glossy_grid_keeps_a_share_of_bsdf_sampling():
    """Under a sky that is black but for a faint half and one small light far from the
    lobe, half the cell centres of a sharp conductor see nothing, yet each cell keeps at least a third of the mean
    importance (GLOSSY_FLOOR: half the mean on top of the clamped value): grid samples
    still cover the whole lobe, for the lights that the centres misjudge. A diffuse pixel's
    grid has no such floor."""
    radiance = np.zeros((64, 128, 3), np.float32)
    radiance[10:12, 40:42] = 500.0  # a small light
    radiance[:, :64] = 0.01         # a faint half of the sky: the lobe (around u = 0) straddles its edge
    environment = EnvironmentSampling(EnvironmentMap(radiance))
    wo = np.array([0.0, 0.6, 0.8])
    for material, floored in ((Conductor(alpha=0.05, specular=(0.9, 0.9, 0.9)).gpu(), True), (None, False)):
        point = ShadingPoint(np.array([0.0, 1.0, 0.0]), np.full(3, 0.8), (0, 0), material=material, wo=wo)
        p = PixelPass(environment, point, 32, (16, 64), 0, 0, point.visibility_of_surface, (0.0, 0.0))
        importance, _, running, _ = cell_importance(p)
        assert running[-1] > 0
        share = importance.min() / importance.mean()
        if floored:
            # min >= F·S0/N and mean <= (1 + F)·S0/N (the clamp only lowers): F/(1 + F)
            assert share > 0 and share >= GLOSSY_FLOOR / (1 + GLOSSY_FLOOR) - 1e-6, share
        else:
            assert share == 0.0  # the cells whose centres see the black half
