"""`reference` agrees with an independent renderer, Mitsuba 3 (scalar_rgb, `direct`).

Mitsuba's box filter integrates each pixel's footprint; fsgl shades pixel centres by
design, so the comparison renders fsgl's reference with ``pixel_filter="box"`` (passes
jittered over the pixel), the same quantity. Interior pixels only (away from silhouettes).
Measured with tools/compare_mitsuba.py at 128x96, 1024 spp: relMSE 7.5e-4 (clear sky),
1.4e-4 (overcast), 9.2e-4 (interior), 3.3e-5 (night); mean ratios within 0.12%.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from fsgl.materials import Conductor
from fsgl.metrics import interior_mask, mean_ratio, relative_mse
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.scene import Scene, load_scene

mitsuba_reference = pytest.importorskip("mitsuba_reference")

MAX_RELATIVE_MSE = 2e-3   # issue 2's agreement target
MAX_BIAS = 0.01           # mean ratio within 1%


def assert_reference_agrees(gl_ctx, scene: Scene, label: str, spp: int = 1024) -> None:
    """fsgl's box-filtered `reference` against Mitsuba's `direct` on the interior pixels."""
    renderer = Renderer(scene, gl_ctx)
    gbuffer = renderer.gbuffer()
    normal = gbuffer.read("normal")
    mask = interior_mask(gbuffer.read("position")[..., 3] > 0, normal[..., 3], normal[..., :3])
    gbuffer.release()
    ours = renderer.render("reference", spp=spp, pixel_filter="box")
    renderer.release()
    theirs = mitsuba_reference.render_mitsuba(scene, spp=spp)
    error, ratio = relative_mse(ours, theirs, mask), mean_ratio(ours, theirs, mask)
    summary = f"{label}: relMSE {error:.3e}, mean ratio {ratio:.4f} over {int(mask.sum())} pixels"
    print(summary)
    assert mask.sum() > 4000, summary
    assert error <= MAX_RELATIVE_MSE, summary
    assert abs(ratio - 1.0) <= MAX_BIAS, summary


@pytest.mark.parametrize("env_name", ["clear_sky", "overcast"])
def test_reference_agrees_with_mitsuba_on_interior_pixels(gl_ctx, env_name):
    base = load_scene(DEFAULT_SCENE)
    scene = base.with_overrides(width=128, height=96, environment=replace(
        base.environment, path=ASSETS_DIR / "env" / f"{env_name}.exr"))
    assert_reference_agrees(gl_ctx, scene, env_name)


@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.6])
def test_conductor_reference_agrees_with_mitsuba(gl_ctx, alpha):
    """Every surface of the default scene a GGX conductor (Mitsuba's twosided roughconductor,
    visible-normal sampling) under the clear sky's sun."""
    base = load_scene(DEFAULT_SCENE)
    metals = (Conductor(alpha, (0.95, 0.64, 0.54)), Conductor(alpha, (0.9, 0.9, 0.9)))
    objects = tuple(replace(obj, material=metals[k % 2]) for k, obj in enumerate(base.objects))
    assert_reference_agrees(gl_ctx, replace(base, objects=objects).with_overrides(width=128, height=96),
                            f"conductor alpha {alpha}")
