"""Emissive surfaces light the scene (fsgl/emitters.py, glsl/lighting/emitters.glsl): the
furnace, the irradiance of a panel against quadrature, textures, sidedness. Against
Mitsuba's area emitter: tests/test_reference_mitsuba.py (`emitter-panel-night`).

Emitter sampling is Monte Carlo: each check compares a mean over pixels, with a bound of
a few standard errors measured from the pixels' own spread.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from fsgl.materials import Pbr, Texture, Unlit
from fsgl.mesh import Mesh
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject

pytestmark = pytest.mark.filterwarnings("ignore:.*the environment is black")
NIGHT = Environment(constant=(0.0, 0.0, 0.0))
ALBEDO = 0.5
PANEL_HEIGHT = 1.5


def quad(corners: list[list[float]], name: str, uvs: bool = False) -> Mesh:
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64) if uvs else None
    return Mesh.create(np.array(corners, np.float64), np.array([[0, 1, 2], [0, 2, 3]]), source=name, uvs=uv)


def ground(side: float = 2.0) -> SceneObject:
    mesh = quad([[-side, 0, -side], [-side, 0, side], [side, 0, side], [side, 0, -side]], "ground")
    return SceneObject(mesh, albedo=(ALBEDO,) * 3, name="ground")


def panel(material, x0: float = -0.5, x1: float = 0.5, double_sided: bool = True, facing_down: bool = True) -> SceneObject:
    """A horizontal panel over x0..x1, z -0.5..0.5 at PANEL_HEIGHT, u along +x; its front
    (counter-clockwise) faces down, or up."""
    corners = [[x0, PANEL_HEIGHT, -0.5], [x1, PANEL_HEIGHT, -0.5], [x1, PANEL_HEIGHT, 0.5], [x0, PANEL_HEIGHT, 0.5]]
    mesh = quad(corners if facing_down else corners[::-1], "panel", uvs=True)
    return SceneObject(mesh, name="panel", material=material, double_sided=double_sided)


TOP = Camera((0.0, 1.2, 0.001), (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), 60.0, 48, 48)  # under the panel


def ground_pixels(gl_ctx, objects, sampler: str = "fs-product", spp: int = 32, camera: Camera = TOP,
                  seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The ground's pixels (luminance-free: channel 0) and their positions."""
    renderer = Renderer(Scene(camera, NIGHT, objects), gl_ctx)
    image = renderer.render(sampler, spp, aa=1, seed=seed)
    aovs = renderer.aovs(["position", "object"])
    renderer.release()
    on_ground = aovs["object"] == 0
    return image[on_ground][:, 0], aovs["position"][on_ground]


def assert_mean_close(values: np.ndarray, expected: float | np.ndarray, sigmas: float = 4.0) -> None:
    error = values - expected
    bound = sigmas * error.std() / math.sqrt(len(values)) + 1e-6
    assert abs(error.mean()) <= bound, f"mean error {error.mean():.4g} beyond {bound:.4g} ({len(values)} pixels)"


@pytest.mark.parametrize("sampler", ["fs-product", "brdf", "reference"])
def test_an_emissive_room_is_a_furnace(gl_ctx, sampler):
    """A ground inside a closed box whose walls emit L (both sides) under a black sky: the
    ground's radiance is albedo × L, whatever samples the environment."""
    box = trimesh.creation.box(extents=(4.0, 4.0, 4.0))
    room = SceneObject(Mesh.create(box.vertices + [0.0, 1.9, 0.0], box.faces, source="room"), name="room",
                       material=Pbr(base_color=(0.0, 0.0, 0.0), emissive=(1.0, 1.0, 1.0)))
    camera = Camera((0.0, 2.5, 0.01), (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), 40.0, 40, 40)
    values, _ = ground_pixels(gl_ctx, (ground(1.0), room), sampler, 32, camera)
    assert len(values) > 1000
    assert_mean_close(values, ALBEDO)


def panel_irradiance(points: np.ndarray, x0: float = -0.5, x1: float = 0.5, n: int = 4096,
                     z0: float = -0.5, z1: float = 0.5) -> np.ndarray:
    """E at ground points (N, 3) from a uniform radiance-1 panel over x0..x1, z0..z1 at
    PANEL_HEIGHT: ∫ cos_x cos_y / d² dA by a fixed stratified quadrature."""
    k = int(math.sqrt(n))
    s = (np.arange(k) + 0.5) / k
    ys = np.stack(np.meshgrid(x0 + (x1 - x0) * s, z0 + (z1 - z0) * s), -1).reshape(-1, 2)
    d = np.concatenate([ys[None, :, :1], np.full((1, len(ys), 1), PANEL_HEIGHT), ys[None, :, 1:]], -1) - points[:, None]
    d2 = (d * d).sum(-1)
    cos = d[..., 1] / np.sqrt(d2)
    return (cos * cos / d2).mean(axis=1) * (x1 - x0) * (z1 - z0)


def test_a_panel_lights_the_ground_by_its_irradiance(gl_ctx):
    """A radiance-2 panel over a black night: each ground pixel is albedo/π · 2 · E, E the
    panel's irradiance there (quadrature), on average over the pixels."""
    values, points = ground_pixels(gl_ctx, (ground(), panel(Pbr(base_color=(0, 0, 0), emissive=(2.0, 2.0, 2.0)))))
    expected = ALBEDO / math.pi * 2.0 * panel_irradiance(points)
    assert len(values) > 1000 and expected.min() > 0.05
    assert_mean_close(values, expected)


def test_a_textured_emitter_emits_its_texture_and_an_unlit_surface_nothing(gl_ctx):
    """A panel whose emission texture is black on its -x half lights as the +x half alone
    (its samples are drawn where the texture is bright, none left out); an unlit panel,
    shown as it is, lights nothing (as Blender's glTF importer makes it)."""
    half = np.zeros((8, 8, 3), np.uint8)
    half[:, 4:] = 255
    textured = Pbr(base_color=(0, 0, 0), emissive=(2.0, 2.0, 2.0), emissive_texture=Texture(half))
    values, points = ground_pixels(gl_ctx, (ground(), panel(textured)), spp=64)
    # The texture's two middle columns blend across x = 0 (bilinear): a quarter texel of
    # ramp either side, symmetric, so the half panel's irradiance stands for it.
    expected = ALBEDO / math.pi * 2.0 * panel_irradiance(points, 0.0, 0.5)
    assert_mean_close(values, expected, sigmas=5.0)
    unlit, _ = ground_pixels(gl_ctx, (ground(), panel(Unlit((0.5, 0.5, 0.5), Texture(half)))), spp=8)
    assert unlit.max() == 0.0


def test_a_single_sided_emitter_lights_only_what_its_front_faces(gl_ctx):
    """glTF's doubleSided: false: the panel's front faces up, away from the ground, which
    then gets nothing; two-sided, it is lit."""
    material = Pbr(base_color=(0, 0, 0), emissive=(2.0, 2.0, 2.0))
    away, _ = ground_pixels(gl_ctx, (ground(), panel(material, double_sided=False, facing_down=False)))
    assert away.max() == 0.0
    both, _ = ground_pixels(gl_ctx, (ground(), panel(material, facing_down=False)))
    assert both.mean() > 0.05


@pytest.mark.parametrize("visibility", ["voxel", "cube"])
def test_emitters_light_in_every_visibility_mode(gl_ctx, visibility):
    """The panel's light reaches the ground in the approximate modes too: each stops its
    shadow rays short of the emitter (no self-shadowing by the emitter's own surface)."""
    renderer = Renderer(Scene(TOP, NIGHT, (ground(), panel(Pbr(base_color=(0, 0, 0), emissive=(2.0, 2.0, 2.0))))),
                        gl_ctx)
    exact = renderer.render("fs-product", 32, aa=1)
    other = renderer.render("fs-product", 32, aa=1, visibility=visibility)
    renderer.release()
    assert exact.mean() > 0.05
    np.testing.assert_allclose(other.mean(), exact.mean(), rtol=0.02)


def test_a_cut_out_emitter_emits_only_where_it_covers(gl_ctx):
    """An emissive "mask" panel whose alpha keeps two opposite quadrants (u < ½, v < ½ and
    u > ½, v > ½: x < 0, z < 0 and x > 0, z > 0) lights the ground as those two alone; at
    "blend" with base_alpha ½ and no texture, as half the panel."""
    alpha = np.zeros((64, 64, 4), np.uint8)
    alpha[..., :3] = 255
    alpha[:32, :32, 3] = alpha[32:, 32:, 3] = 255
    masked = Pbr(base_color=(0, 0, 0), emissive=(2.0, 2.0, 2.0), base_color_texture=Texture(alpha), alpha_mode="mask")
    values, points = ground_pixels(gl_ctx, (ground(), panel(masked)), spp=64)
    quadrants = panel_irradiance(points, -0.5, 0.0, z0=-0.5, z1=0.0) + panel_irradiance(points, 0.0, 0.5, z0=0.0, z1=0.5)
    assert_mean_close(values, ALBEDO / math.pi * 2.0 * quadrants, sigmas=5.0)
    blended = Pbr(base_color=(0, 0, 0), emissive=(2.0, 2.0, 2.0), alpha_mode="blend", base_alpha=0.5)
    values, points = ground_pixels(gl_ctx, (ground(), panel(blended)), spp=64)
    assert_mean_close(values, ALBEDO / math.pi * 1.0 * panel_irradiance(points), sigmas=5.0)


def test_a_cut_out_emitter_takes_its_vertex_alphas_as_the_camera_does(gl_ctx):
    """A "mask" panel whose vertex alphas run from 0 at x = -½ to 1 at x = ½ (cutoff ½): the
    camera sees its +x half, and the ground is lit by that half alone."""
    material = Pbr(base_color=(0, 0, 0), emissive=(2.0, 2.0, 2.0), alpha_mode="mask")
    lamp = panel(material)
    colors = np.ones((4, 4), np.float32)
    colors[:, 3] = [0.0, 1.0, 1.0, 0.0]  # the corners at x0, x1, x1, x0
    lamp = SceneObject(Mesh.create(lamp.mesh.vertices, lamp.mesh.faces, source="panel", uvs=lamp.mesh.uvs,
                                   colors=colors), name="panel", material=material)
    values, points = ground_pixels(gl_ctx, (ground(), lamp), spp=64)
    assert_mean_close(values, ALBEDO / math.pi * 2.0 * panel_irradiance(points, 0.0, 0.5), sigmas=5.0)


def test_large_emission_textures_are_kept_as_block_means():
    """The emitter atlas keeps a texture at most ATLAS_TEXTURE_SIDE a side: k x k block
    means, k the least factor that fits, so the light it sheds keeps its mean."""
    from fsgl.emitters import ATLAS_TEXTURE_SIDE, reduced
    image = np.random.default_rng(3).random((2 * ATLAS_TEXTURE_SIDE, 3 * ATLAS_TEXTURE_SIDE, 4)).astype(np.float32)
    small = reduced(image)
    assert small.shape == (2 * ATLAS_TEXTURE_SIDE // 3, ATLAS_TEXTURE_SIDE, 4)
    np.testing.assert_allclose(small[0, 0], image[:3, :3].mean(axis=(0, 1)), rtol=1e-5)
    assert reduced(image[:8, :8]) is not None and reduced(image[:8, :8]).shape == (8, 8, 4)
