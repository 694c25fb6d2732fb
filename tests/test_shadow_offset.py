"""How far `exact` shadow rays start off their surface (fsgl.geometry.shadow_offsets): far
enough that a triangle never shadows itself, wherever it lies, and no farther, so that a
shadow stays where its caster puts it however large the rest of the scene is.

The cause these pin: until December 2026 every ray started 1e-4 of the scene's diagonal off
its surface. Beside the default scene's 48-unit ground that is 6.8e-3, a fifth of a pixel
on the glossy sphere at 128x96; where the knot's shadow crossed the sun's highlight on an
alpha 0.05 conductor, fsgl came out 0.94% brighter than Mitsuba 3 (whose rays start a few
ulps off). tests/test_reference_mitsuba.py holds that comparison to 0.3% now.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fsgl.geometry import SHADOW_OFFSET_ULPS, shadow_offsets
from fsgl.lights import Light
from fsgl.mesh import Mesh
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject

NIGHT = Environment(constant=(0.0, 0.0, 0.0))
ALBEDO = (0.8, 0.8, 0.8)


def quad(centre, u, v) -> Mesh:
    """The parallelogram centre ± u ± v, counter-clockwise seen from u × v."""
    c, u, v = (np.asarray(x, np.float64) for x in (centre, u, v))
    corners = np.array([c - u - v, c + u - v, c + u + v, c - u + v])
    return Mesh.create(corners, np.array([[0, 1, 2], [0, 2, 3]]), source="quad")


def floor_under_a_roof(ground_size: float | None) -> Scene:
    """A floor at y = 0 seen from above, a roof strip 0.05 above its left half (x < 0), a
    sun at 45 degrees from the left: the roof's shadow reaches x = 0.05, beside it. With
    ``ground_size``, a ground of that half-size 1 below, which only the scene's size sees."""
    objects = [SceneObject(quad((0, 0, 0), (0.5, 0, 0), (0, 0, -0.5)), albedo=ALBEDO, name="floor"),
               SceneObject(quad((-0.25, 0.05, 0), (0.25, 0, 0), (0, 0, -0.5)), albedo=ALBEDO, name="roof")]
    if ground_size is not None:
        objects.append(SceneObject(quad((0, -1, 0), (ground_size, 0, 0), (0, 0, -ground_size)), albedo=ALBEDO,
                                   name="ground"))
    camera = Camera(eye=(0.0, 3.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0), fov_y=20.0,
                    width=96, height=96)
    sun = Light("directional", 2.0, direction=(1.0, -1.0, 0.0))
    return Scene(camera, NIGHT, tuple(objects), (sun,))


def lit_floor_columns(gl_ctx, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(x of each floor pixel, whether the sun reaches it) over the floor's visible pixels."""
    renderer = Renderer(scene, gl_ctx)
    try:
        image = renderer.render("mis", 4, pixel_filter="center", aa=1)  # black sky: the sun's share alone
        aovs = renderer.aovs(["position", "object", "coverage"])
    finally:
        renderer.release()
    floor = (aovs["object"] == 0) & (aovs["coverage"] == 1.0)
    return aovs["position"][..., 0][floor], image[..., 0][floor] > 0.0


@pytest.mark.parametrize("ground_size", [None, 1000.0])
def test_a_shadow_stays_where_its_caster_puts_it_on_a_large_ground(gl_ctx, ground_size):
    """The roof's shadow edge at x = 0.05, whether or not a 2000-unit ground makes the scene
    large (before: rays started 0.14 off the floor, above the roof, and the shadow went)."""
    x, lit = lit_floor_columns(gl_ctx, floor_under_a_roof(ground_size))
    pixel = 1.0 / 96 * 2 * 3.0 * math.tan(math.radians(10.0))  # the floor's width of a pixel
    shadowed_strip, lit_strip = (x > pixel) & (x < 0.05 - pixel), x > 0.05 + pixel
    assert shadowed_strip.sum() > 100 and lit_strip.sum() > 1000
    assert not lit[shadowed_strip].any() and lit[lit_strip].all()


@pytest.mark.parametrize("distance", [0.0, 300.0, 30000.0])
def test_a_surface_far_from_the_origin_does_not_shadow_itself(gl_ctx, distance):
    """White furnace on a tilted plane ``distance`` from the origin, seen from 2 units: with
    no occluder every cosine sample sees the sky, so every pixel is albedo x L exactly. An
    offset that does not grow with the coordinates lets the plane shadow itself there."""
    normal = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    u = np.cross(normal, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    centre = np.array([1.0, 0.5, -1.0]) * distance / math.sqrt(2.25)
    plane = SceneObject(quad(centre, 5.0 * u, 5.0 * np.cross(u, normal)), albedo=(0.7, 0.5, 0.3), name="plane")
    camera = Camera(eye=tuple(centre + 2.0 * normal + 0.5 * u), target=tuple(centre), fov_y=50.0, width=48, height=36)
    renderer = Renderer(Scene(camera, Environment(constant=(1.0, 1.0, 1.0)), (plane,)), gl_ctx)
    try:
        covered = renderer.gbuffer().read("position")[..., 3] > 0
        image = renderer.render("brdf", spp=32, pixel_filter="center", aa=1)
    finally:
        renderer.release()
    assert covered.all()
    np.testing.assert_allclose(image[covered], np.broadcast_to([0.7, 0.5, 0.3], image[covered].shape), rtol=1e-3)


def test_each_pixel_carries_its_triangles_offset(gl_ctx):
    """material.w of the G-buffer: SHADOW_OFFSET_ULPS float32 ulps of the largest |coordinate|
    of the triangle seen there, per triangle (a near and a far quad)."""
    near = quad((-0.6, 0.0, 0.0), (0.5, 0.0, 0.0), (0.0, 0.5, 0.0))
    far = quad((20.0, 0.0, -40.0), (15.0, 0.0, 0.0), (0.0, 15.0, 0.0))  # largest |coordinate| 40
    camera = Camera(eye=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov_y=60.0, width=64, height=48)
    scene = Scene(camera, NIGHT, (SceneObject(near, name="near"), SceneObject(far, name="far")))
    renderer = Renderer(scene, gl_ctx)
    try:
        gbuffer = renderer.gbuffer()
        offset, objects = gbuffer.read("material")[..., 3], gbuffer.read("geometric")[..., 3]
        covered = gbuffer.read("position")[..., 3] > 0
    finally:
        renderer.release()
    for index, mesh in enumerate((near, far)):
        seen = covered & (objects == index)
        assert seen.sum() > 20
        expected = shadow_offsets(mesh.vertices[mesh.faces].astype(np.float32))
        assert np.all(offset[seen] == expected[0]) and expected[0] == expected[1]
    assert expected[0] == pytest.approx(SHADOW_OFFSET_ULPS * 2.0 ** -23 * 40.0, rel=1e-6)
