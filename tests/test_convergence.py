"""Every sampler converges to `reference` as M grows, and the grid samplers as the grid
grows with M, at the rate expected (the figures quoted were measured at 48x36)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fsgl.metrics import relative_mse
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.scene import load_scene

# Under pytest-xdist (the README's test command) one worker runs this whole module:
# its tests share the module's 4096-spp reference.
pytestmark = pytest.mark.xdist_group("test_convergence")


@pytest.fixture(scope="module")
def overcast(gl_ctx):
    """The default scene under the smooth map, small, and its converged reference."""
    base = load_scene(DEFAULT_SCENE)
    scene = base.with_overrides(width=48, height=36, environment=replace(
        base.environment, path=ASSETS_DIR / "env" / "overcast.exr"))
    renderer = Renderer(scene, gl_ctx)
    reference = renderer.render("reference", spp=4096, pixel_filter="center")
    yield renderer, reference
    renderer.release()


# Monte Carlo samplers: relMSE ∝ 1/M, so 16x the samples should give about 1/16 the
# error (measured 15-17x at 48x36); require 8x.
@pytest.mark.parametrize("sampler", ["brdf", "env", "mis", "resample", "dither", "fs-mis", "fs-product"])
def test_error_falls_as_one_over_m(overcast, sampler):
    renderer, reference = overcast
    errors = [np.mean([relative_mse(renderer.render(sampler, spp=m, seed=s), reference) for s in range(2)])
              for m in (8, 128)]
    assert errors[1] < errors[0] / 8, errors


# The deterministic diffusion samplers beat 1/M at large M (measured 220x and 1100x for
# M 8 -> 512 on a 16x64 grid); require 30x.
@pytest.mark.parametrize("sampler", ["fs", "fs-serpentine"])
def test_diffusion_samplers_converge_with_m(overcast, sampler):
    renderer, reference = overcast
    errors = [relative_mse(renderer.render(sampler, spp=m), reference) for m in (8, 512)]
    assert errors[1] < errors[0] / 30, errors


# Growing the grid with M = N/32 (8x32/8 -> 32x128/128): measured 17x (resample),
# 2.5x (fs), 7.6x (fs-serpentine); the error must fall at every step.
@pytest.mark.parametrize("sampler, factor", [("resample", 8), ("fs", 2), ("fs-serpentine", 4)])
def test_grid_samplers_converge_as_the_grid_grows(overcast, sampler, factor):
    renderer, reference = overcast
    errors = [relative_mse(renderer.render(sampler, spp=m, grid=g), reference)
              for g, m in (((8, 32), 8), ((16, 64), 32), ((32, 128), 128))]
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[2] < errors[0] / factor, errors
