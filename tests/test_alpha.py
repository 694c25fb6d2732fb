"""glTF's alpha (fsgl.materials.Pbr alpha_mode, glsl/gbuffer/coverage.glsl and the exact
shadow rays' any-hit test, fsgl/visibility/bvh_alpha.py): cut-out texels are absent for the
camera and for shadow rays; "blend" covers its fraction of what lies behind; "opaque"
ignores alpha.

The shadows are tested under a black sky with one point light (fsgl.lights): its share is
exact, so a lit ground pixel is its prediction to float precision and a shadowed one 0.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from fsgl.errors import FsglError
from fsgl.lights import Light, irradiance
from fsgl.materials import Pbr, Texture
from fsgl.mesh import Mesh
from fsgl.model import scene_from_model
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene
from fsgl.scene_writer import save_scene

from gltf_files import quad_gltf

pytestmark = pytest.mark.filterwarnings("ignore:.*the environment is black")
NIGHT = Environment(constant=(0.0, 0.0, 0.0))
GROUND_ALBEDO = (0.5, 0.5, 0.5)
LAMP = Light("point", 4.0, position=(0.0, 2.0, 0.0))
CAMERA = Camera((0.0, 2.6, 2.4), (0.0, 0.2, 0.0), (0.0, 1.0, 0.0), 55.0, 64, 48)
# 64x64 texels, alpha 1 in the top-left and bottom-right quadrants, 0 in the others: far
# from the quadrants' edges bilinear filtering leaves the values alone.
QUADRANTS = np.zeros((64, 64, 4), np.uint8)
QUADRANTS[..., :3] = 200
QUADRANTS[:32, :32, 3] = QUADRANTS[32:, 32:, 3] = 255


def ground() -> SceneObject:
    mesh = Mesh.create(np.array([[-3, 0, -3], [3, 0, -3], [3, 0, 3], [-3, 0, 3]], np.float64),
                       np.array([[0, 2, 1], [0, 3, 2]]), source="ground")
    return SceneObject(mesh, albedo=GROUND_ALBEDO, name="ground")


def card(material: Pbr, height: float = 1.0, colors: np.ndarray | None = None) -> SceneObject:
    """A 1 x 1 horizontal card at ``height``, centred over the origin, uv (0, 0) at its
    (-x, -z) corner: texture column u along +x, row v along +z."""
    vertices = np.array([[-0.5, height, -0.5], [0.5, height, -0.5], [0.5, height, 0.5], [-0.5, height, 0.5]])
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)
    mesh = Mesh.create(vertices, np.array([[0, 2, 1], [0, 3, 2]]), source="card", uvs=uvs, colors=colors)
    return SceneObject(mesh, name="card", material=material)


def render(gl_ctx, objects: tuple[SceneObject, ...], sampler: str = "fs-product", spp: int = 16,
           camera: Camera = CAMERA, **settings) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    renderer = Renderer(Scene(camera, NIGHT, objects, (LAMP,)), gl_ctx)
    image = renderer.render(sampler, spp, **{"aa": 1, "pixel_filter": "center", **settings})
    aovs = renderer.aovs(["position", "object"])
    renderer.release()
    return image, aovs


def lit(position: np.ndarray) -> np.ndarray:
    """The lamp's unshadowed light on the ground at ``position``: albedo/π · cos · E."""
    to_light, _, e = irradiance(LAMP, position)
    return np.asarray(GROUND_ALBEDO) / math.pi * np.clip(to_light[..., 1], 0, None)[..., None] * e


def card_quadrant_shadows(position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground points whose ray to the lamp crosses the card (at y = 1) in an opaque
    quadrant, and in a cut-out one, well inside each (the ray meets y = 1 halfway up)."""
    crossing = position[..., [0, 2]] / 2.0  # where the ray from (x, 0, z) to (0, 2, 0) meets y = 1
    u, v = crossing[..., 0] + 0.5, crossing[..., 1] + 0.5
    inside = lambda c: (np.abs(c - 0.25) < 0.15) | (np.abs(c - 0.75) < 0.15)  # noqa: E731
    clear = inside(u) & inside(v)
    solid = clear & ((u < 0.5) == (v < 0.5))
    return solid, clear & ~solid


MASKED = Pbr(base_color=(0.8, 0.8, 0.8), base_color_texture=Texture(QUADRANTS), alpha_mode="mask")


def masked_card_under_the_lamp(gl_ctx, visibility: str) -> dict[str, np.ndarray]:
    """The MASKED card over the ground: asserts that the lamp lights the ground through its
    cut-out quadrants exactly and not through its opaque ones; the AOVs of the render."""
    image, aovs = render(gl_ctx, (ground(), card(MASKED)), visibility=visibility)
    assert_lit_through_the_holes(image, aovs)
    return aovs


def assert_lit_through_the_holes(image: np.ndarray, aovs: dict[str, np.ndarray]) -> None:
    """The lamp lights the ground exactly through the card's cut-out quadrants, and not at
    all through its opaque ones (a render of the card over the ground, with its AOVs)."""
    solid, holes = card_quadrant_shadows(aovs["position"])
    on_ground = aovs["object"] == 0
    solid, holes = solid & on_ground, holes & on_ground
    assert solid.sum() > 20 and holes.sum() > 20
    assert image[solid].max() == 0.0
    np.testing.assert_allclose(image[holes], lit(aovs["position"])[holes], rtol=1e-4)


def test_a_masks_holes_show_what_is_behind_and_its_shadow_has_them_too(gl_ctx):
    """The camera sees the ground through the card's cut-out quadrants and the card in the
    others; the lamp lights the ground through the holes exactly and not through the card."""
    aovs = masked_card_under_the_lamp(gl_ctx, "exact")
    # The camera: the card's own pixels are its opaque quadrants' only.
    seen = aovs["object"] == 1
    card_uv = aovs["position"][..., [0, 2]] + 0.5
    assert seen.sum() > 20
    assert (((card_uv[seen][:, 0] < 0.5) == (card_uv[seen][:, 1] < 0.5)) | near_edges(card_uv[seen])).all()


@pytest.mark.parametrize("visibility", ["voxel", "cube"])
def test_approximate_shadows_have_the_masks_holes(gl_ctx, visibility):
    """`voxel` and `cube` visibility: a cut-out card marks only the voxels, and draws only
    the cube-map texels, where it covers, so the lamp lights the ground through its holes
    (half a unit wide; voxels of 0.003) and not through its opaque quadrants; before, the
    whole card shadowed."""
    masked_card_under_the_lamp(gl_ctx, visibility)


def near_edges(uv: np.ndarray, width: float = 0.03) -> np.ndarray:
    return (np.abs(uv - 0.5) < width).any(axis=-1)


def test_opaque_ignores_alpha(gl_ctx):
    opaque = Pbr(base_color=(0.8, 0.8, 0.8), base_color_texture=Texture(QUADRANTS))
    image, aovs = render(gl_ctx, (ground(), card(opaque)))
    solid, holes = card_quadrant_shadows(aovs["position"])
    assert image[(solid | holes) & (aovs["object"] == 0)].max() == 0.0


def test_vertex_alpha_and_base_alpha_multiply_the_coverage(gl_ctx):
    """Vertex alphas 1 on the card's -x side and 0 on its +x side, base_alpha 0.8, cutoff
    0.45: a = 0.8 (1 - s) at x = s - 0.5 passes the cutoff left of s = 0.4375."""
    colors = np.array([[1, 1, 1, 1], [1, 1, 1, 0], [1, 1, 1, 0], [1, 1, 1, 1]], np.float64)
    mask = Pbr(base_color=(0.8, 0.8, 0.8), alpha_mode="mask", alpha_cutoff=0.45, base_alpha=0.8)
    image, aovs = render(gl_ctx, (ground(), card(mask, colors=colors)))
    x_at_card = aovs["position"][..., 0] / 2.0
    z_at_card = aovs["position"][..., 2] / 2.0
    under = (aovs["object"] == 0) & (np.abs(z_at_card) < 0.4)
    shadowed = under & (x_at_card > -0.45) & (x_at_card < -0.1)
    through = under & (x_at_card > 0.0) & (x_at_card < 0.45)
    assert shadowed.sum() > 10 and through.sum() > 10
    assert image[shadowed].max() == 0.0
    np.testing.assert_allclose(image[through], lit(aovs["position"])[through], rtol=1e-4)


def test_blend_at_half_covers_half_for_the_camera_and_the_lamp(gl_ctx):
    """base_alpha 0.5, "blend": the card's shadow passes half the lamp's light on average,
    and seen from above through many sub-pixel positions (the box filter) a pixel is the
    mean of the card and the ground behind it."""
    blend = Pbr(base_color=(0.8, 0.8, 0.8), roughness=1.0, alpha_mode="blend", base_alpha=0.5)
    image, aovs = render(gl_ctx, (ground(), card(blend)), "fs-product", 32)
    under = (aovs["object"] == 0) & (np.abs(aovs["position"][..., 0]) < 0.8) & (np.abs(aovs["position"][..., 2]) < 0.8)
    ratio = image[under].sum() / lit(aovs["position"])[under].sum()
    # One shadow ray per pixel toward the lamp: a binomial mean over the pixels.
    assert under.sum() > 100 and abs(ratio - 0.5) < 4 * math.sqrt(0.25 / under.sum()), ratio
    top = Camera((0.0, 3.0, 0.001), (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), 10.0, 12, 12)  # the card fills the view
    passes, spp = 64, 2
    mixed, _ = render(gl_ctx, (ground(), card(blend)), "reference", passes * spp, top, pixel_filter="box")
    opaque, _ = render(gl_ctx, (ground(), card(replace(blend, alpha_mode="opaque"))), "reference", passes * spp, top,
                       pixel_filter="box")
    bare, _ = render(gl_ctx, (ground(),), "reference", passes * spp, top, pixel_filter="box")
    expected = 0.5 * opaque + 0.5 * 0.5 * bare  # the ground behind is in the card's half shadow
    np.testing.assert_allclose(mixed.mean(), expected.mean(), rtol=0.05)


def test_alpha_keys_load_from_gltf_and_scene_files(tmp_path):
    path = quad_gltf(tmp_path / "leaf.gltf", {"alphaMode": "MASK", "alphaCutoff": 0.3,
                                              "pbrMetallicRoughness": {"baseColorFactor": [1, 0.5, 0.25, 0.75]}})
    (obj,) = scene_from_model(path, ground=False).objects
    assert (obj.material.alpha_mode, obj.material.alpha_cutoff, obj.material.base_alpha) == ("mask", 0.3, 0.75)
    scene = scene_from_model(path, ground=False)
    save_scene(scene, tmp_path / "leaf.toml")
    text = (tmp_path / "leaf.toml").read_text()
    assert 'alpha_mode = "mask"' in text and "alpha_cutoff = 0.3" in text
    assert load_scene(tmp_path / "leaf.toml").objects[0].material == obj.material
    gltf = json.loads(path.read_text())
    gltf["materials"][0]["alphaMode"] = "BLEND"
    path.write_text(json.dumps(gltf))
    assert scene_from_model(path, ground=False).objects[0].material.alpha_mode == "blend"


def test_a_bad_alpha_mode_is_a_one_line_error(tmp_path):
    from fsgl.resources import ASSETS_DIR
    scene_file = tmp_path / "bad.toml"
    scene_file.write_text(f'[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "{ASSETS_DIR / "meshes" / "ground.ply"}"\n'
                          'material = "pbr"\nalpha_mode = "cutout"\n')
    with pytest.raises(FsglError, match="alpha_mode must be one of opaque, mask, blend, got 'cutout'"):
        load_scene(scene_file)


def test_from_pyrender_keeps_the_alpha_mode():
    pyrender = pytest.importorskip("pyrender")
    import trimesh
    material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[1.0, 0.5, 0.25, 0.6], alphaMode="BLEND",
                                                  alphaCutoff=0.2)
    scene = pyrender.Scene()
    scene.add(pyrender.Mesh.from_trimesh(trimesh.creation.box(), material=material))
    (obj,) = Scene.from_pyrender(scene, NIGHT).objects
    assert (obj.material.alpha_mode, obj.material.alpha_cutoff) == ("blend", 0.2)
    assert obj.material.base_alpha == pytest.approx(0.6)  # pyrender keeps float32


def test_an_unlit_mask_has_holes_for_the_camera_and_the_lamp(gl_ctx, tmp_path):
    """KHR_materials_unlit with alphaMode MASK (foliage and decal cards): the colour
    texture's alpha cuts its holes as a pbr's does, in the G-buffer and the shadow rays."""
    from fsgl.materials import Unlit
    unlit = Unlit((0.8, 0.8, 0.8), Texture(QUADRANTS), alpha_mode="mask")
    image, aovs = render(gl_ctx, (ground(), card(unlit)))
    solid, holes = card_quadrant_shadows(aovs["position"])
    on_ground = aovs["object"] == 0
    assert image[solid & on_ground].max() == 0.0
    np.testing.assert_allclose(image[holes & on_ground], lit(aovs["position"])[holes & on_ground], rtol=1e-4)
    path = quad_gltf(tmp_path / "decal.gltf", {"alphaMode": "BLEND", "extensions": {"KHR_materials_unlit": {}},
                                               "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.25]}})
    (obj,) = scene_from_model(path, ground=False).objects
    assert isinstance(obj.material, Unlit) and (obj.material.alpha_mode, obj.material.base_alpha) == ("blend", 0.25)
