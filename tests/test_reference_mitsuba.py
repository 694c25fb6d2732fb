"""`reference` agrees with an independent renderer, Mitsuba 3 (scalar_rgb, `direct`).

Mitsuba's box filter integrates each pixel's footprint; fsgl shades pixel centres by
design, so the comparison renders fsgl's reference with ``pixel_filter="box"`` (passes
jittered over the pixel), the same quantity. Interior pixels only (away from silhouettes).
Measured here at 128x96, 1024 spp: relMSE 4.9e-4 (clear sky), 1.3e-4 (overcast), mean
ratios within 0.03%; GGX conductors of alpha 0.05, 0.2 and 0.6 under the clear sky's sun
2.7e-4, 2.0e-4, 3.6e-4, within 0.05% (before December 2026 the alpha 0.05 one was 0.94%
brighter: shadow rays started 1e-4 of the scene's diagonal off their surface, which moved
the knot's shadow across the sphere's highlight; tests/test_shadow_offset.py). With
punctual lights (the `lamp-` scenes), against Mitsuba's point, directional and spot emitters:
relMSE 1.9e-4, 7.1e-4, 1.9e-4 (the spot's ramp between its cones left out: the two
renderers' falloffs differ there by design) and 6.8e-5 (conductors), mean ratios within 0.5%;
an emissive panel against Mitsuba's area emitter (`emitter-panel-night`): 1.3e-3, 0.9997;
an orthographic camera against Mitsuba's orthographic sensor (`ortho-clear_sky`): 5.3e-4, 1.0003.
Mitsuba's renders come from tests/golden/mitsuba/ where they were made from the same scene,
Mitsuba and variant (tests/mitsuba_reference.py, `stored_render`), else it renders them.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from typing import Callable

import numpy as np
import pytest

from fsgl.lights import Light
from fsgl.materials import Conductor, Pbr
from fsgl.mesh import Mesh
from fsgl.metrics import interior_mask, mean_ratio, relative_mse
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.scene import Environment, Scene, SceneObject, load_scene

mitsuba_reference = pytest.importorskip("mitsuba_reference")

MAX_RELATIVE_MSE = 2e-3   # issue 2's agreement target
MAX_BIAS = 0.01           # mean ratio within 1%
MAX_CONDUCTOR_BIAS = 0.003  # the conductors under the sun: sharp lobes see a shadow edge move


SPP = 1024


def default_scene_under(env_name: str) -> Scene:
    base = load_scene(DEFAULT_SCENE)
    return base.with_overrides(width=128, height=96, environment=replace(
        base.environment, path=ASSETS_DIR / "env" / f"{env_name}.exr"))


def conductor_scene(alpha: float) -> Scene:
    """Every surface of the default scene a GGX conductor (Mitsuba's twosided roughconductor,
    visible-normal sampling) under the clear sky's sun."""
    base = load_scene(DEFAULT_SCENE)
    metals = (Conductor(alpha, (0.95, 0.64, 0.54)), Conductor(alpha, (0.9, 0.9, 0.9)))
    objects = tuple(replace(obj, material=metals[k % 2]) for k, obj in enumerate(base.objects))
    return replace(base, objects=objects).with_overrides(width=128, height=96)


NIGHT = Environment(constant=(0.0, 0.0, 0.0))
LAMPS = {"point": Light("point", 2.0, color=(1.0, 0.85, 0.7), position=(0.6, 1.4, 0.8)),
         "sun": Light("directional", 3.0, direction=(-1.0, -1.5, -0.6)),
         "spot": Light("spot", 6.0, position=(0.2, 2.0, 0.5), direction=(-0.1, -1.0, -0.2),
                       inner_cone_deg=20.0, outer_cone_deg=30.0)}


def lit_scene(base: Callable[[], Scene], lamp: str, environment: Environment | None = None) -> Scene:
    """``base()`` lit by LAMPS[lamp] too, under ``environment`` (default: base's)."""
    scene = base()
    return replace(scene, environment=environment or scene.environment, lights=(LAMPS[lamp],))


# Each comparison by the name its Mitsuba render is stored under (tests/mitsuba_reference.py).
SCENES: dict[str, Callable[[], Scene]] = {
    **{env: partial(default_scene_under, env) for env in ("clear_sky", "overcast")},
    **{f"conductor-{alpha}": partial(conductor_scene, alpha) for alpha in (0.05, 0.2, 0.6)},
    # Punctual lights (fsgl/lights.py) against Mitsuba's point, directional and spot emitters;
    # a black sky (the export leaves it out) and a night of glossy metal.
    "lamp-point-night": partial(lit_scene, partial(default_scene_under, "overcast"), "point", NIGHT),
    "lamp-sun-overcast": partial(lit_scene, partial(default_scene_under, "overcast"), "sun"),
    "lamp-spot-night": partial(lit_scene, partial(default_scene_under, "overcast"), "spot", NIGHT),
    "lamp-point-conductor": partial(lit_scene, partial(conductor_scene, 0.2), "point", NIGHT),
    # An emissive panel (fsgl/emitters.py) against Mitsuba's area emitter, front side down.
    "emitter-panel-night": lambda: panel_scene(),
    # An orthographic camera against Mitsuba's orthographic sensor.
    "ortho-clear_sky": lambda: orthographic(default_scene_under("clear_sky")),
}


def orthographic(scene: Scene) -> Scene:
    """``scene`` seen by a parallel-ray camera 2.6 units high from the same place."""
    return replace(scene, camera=replace(scene.camera, projection="orthographic", ortho_height=2.6))


def panel_scene() -> Scene:
    """The default scene at night under a 2 x 2 emissive panel at y = 2.2, out of view, its
    front (counter-clockwise, Mitsuba's emitting side) facing down."""
    base = default_scene_under("overcast")
    corners = np.array([[-1, 2.2, -1], [1, 2.2, -1], [1, 2.2, 1], [-1, 2.2, 1]], np.float64)
    panel = SceneObject(Mesh.create(corners, np.array([[0, 1, 2], [0, 2, 3]]), source="panel"), name="panel",
                        material=Pbr(base_color=(0.0, 0.0, 0.0), emissive=(3.0, 2.7, 2.4)))
    return replace(base, environment=NIGHT, objects=base.objects + (panel,))
# fsgl's samples where fewer do: under a black sky lit by a point light alone fsgl's pixel
# is exact but for the box filter's positions, so 256 stand against Mitsuba's 1024 (relMSE
# 3.5e-4 and 7.2e-5; the spot's cone edge needs the 1024: 1.4e-3 at 256).
FSGL_SPP = {"lamp-point-night": 256, "lamp-point-conductor": 256}
RAMP_MARGIN_DEG = 1.0  # a pixel's footprint, seen from the spot, at these scenes' distances


def spot_ramps(lights: tuple[Light, ...], position: np.ndarray) -> np.ndarray:
    """Where a spot light's falloff ramps between its cones (± RAMP_MARGIN_DEG): Mitsuba's
    spot falls off linearly in angle there, glTF's (fsgl's) as the square of a ramp in cos."""
    ramps = np.zeros(position.shape[:-1], bool)
    for light in lights:
        if light.kind == "spot":
            to_point = position - np.asarray(light.position)
            cos = (to_point @ light.unit_direction) / np.maximum(np.linalg.norm(to_point, axis=-1), 1e-12)
            angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
            ramps |= (angle > light.inner_cone_deg - RAMP_MARGIN_DEG) & (angle < light.outer_cone_deg + RAMP_MARGIN_DEG)
    return ramps


def assert_reference_agrees(gl_ctx, name: str, max_bias: float = MAX_BIAS) -> None:
    """fsgl's box-filtered `reference` against Mitsuba's `direct` on the interior pixels."""
    scene = SCENES[name]()
    renderer = Renderer(scene, gl_ctx)
    gbuffer = renderer.gbuffer()
    normal, position = gbuffer.read("normal"), gbuffer.read("position")
    mask = interior_mask(position[..., 3] > 0, normal[..., 3], normal[..., :3])
    mask &= ~spot_ramps(scene.lights, position[..., :3])
    gbuffer.release()
    ours = renderer.render("reference", spp=FSGL_SPP.get(name, SPP), pixel_filter="box")
    renderer.release()
    theirs = mitsuba_reference.stored_render(scene, SPP, name)
    error, ratio = relative_mse(ours, theirs, mask), mean_ratio(ours, theirs, mask)
    summary = f"{name}: relMSE {error:.3e}, mean ratio {ratio:.4f} over {int(mask.sum())} pixels"
    print(summary)
    assert mask.sum() > 3500, summary  # of 12288 (a spot's ramp takes 1650 more)
    assert error <= MAX_RELATIVE_MSE, summary
    assert abs(ratio - 1.0) <= max_bias, summary


@pytest.mark.parametrize("env_name", ["clear_sky", "overcast"])
def test_reference_agrees_with_mitsuba_on_interior_pixels(gl_ctx, env_name):
    assert_reference_agrees(gl_ctx, env_name)


def test_orthographic_reference_agrees_with_mitsuba(gl_ctx):
    assert_reference_agrees(gl_ctx, "ortho-clear_sky")


@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.6])
def test_conductor_reference_agrees_with_mitsuba(gl_ctx, alpha):
    assert_reference_agrees(gl_ctx, f"conductor-{alpha}", MAX_CONDUCTOR_BIAS)


@pytest.mark.filterwarnings("ignore:.*Mitsuba's spot falls off")
@pytest.mark.parametrize("name", [name for name in SCENES if name.startswith(("lamp-", "emitter-"))])
def test_lights_agree_with_mitsuba_emitters(gl_ctx, name):
    assert_reference_agrees(gl_ctx, name)


def test_stored_mitsuba_renders_are_of_these_scenes():
    """Each comparison's Mitsuba render is stored for its scene, this Mitsuba and variant
    (else the comparisons render it again, 12 s each); no stored render is left over."""
    keys = mitsuba_reference.stored_keys()
    stale = [name for name, scene in SCENES.items() if keys.get(name) != mitsuba_reference.stored_key(scene(), SPP)]
    assert not stale, (f"stored Mitsuba renders out of date: {stale}; "
                       f"{mitsuba_reference.STORE_VARIABLE}=1 pytest tests/test_reference_mitsuba.py")
    assert set(keys) == set(SCENES)
    assert {p.stem for p in mitsuba_reference.STORED.glob("*.exr")} == set(SCENES)
