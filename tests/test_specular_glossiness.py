"""glTF's KHR_materials_pbrSpecularGlossiness as its own model (fsgl.materials.SpecularGlossiness):
read from a file with its own factors and images, drawn with its textures, and equal to the
metallic-roughness material it is exactly where the conversion is exact (specular 0.04, or
a black diffuse). The BSDF's GLSL against its numpy twin and its white furnace are in
test_materials_gl.py (GLOSSY, FURNACE); sampling and reciprocity in test_bsdf.py."""

from __future__ import annotations

import numpy as np
import pytest

from fsgl.export.mitsuba import export_mitsuba, specular_glossiness_as_pbr
from fsgl.materials import Pbr, SpecularGlossiness, Texture
from fsgl.materials.bsdf import Bsdf
from fsgl.model import model_objects
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR
from fsgl.scene import Scene, load_scene
from fsgl.scene_writer import save_scene
from gltf_files import CHECKER, quad_gltf, quads_gltf
from test_gltf_render import CAMERA, WHITE, gbuffer_target, srgb_decode

EXTENSION = "KHR_materials_pbrSpecularGlossiness"
# 2x2 RGBA: specular codes (sRGB) and glossiness (linear) per texel.
SPECULAR_GLOSSINESS = np.array([[[200, 100, 50, 128], [40, 40, 40, 255]],
                                [[255, 128, 0, 0], [10, 200, 90, 64]]], np.uint8)
FACTORS = {"diffuseFactor": [0.8, 0.5, 0.3, 0.9], "specularFactor": [0.5, 1.0, 0.75], "glossinessFactor": 0.8}


def specular_glossiness_material(**extension: object) -> dict:
    return {"extensions": {EXTENSION: extension}}


def test_a_files_specular_glossiness_material_is_read_as_itself(tmp_path, recwarn):
    """Its factors as the file's floats and its two images as they are (trimesh would turn
    them into 8-bit metallic-roughness ones), also beside a metallic-roughness material of
    the same diffuse factor and with no names to tell them apart."""
    material = specular_glossiness_material(**FACTORS, diffuseTexture={"index": 0},
                                            specularGlossinessTexture={"index": 1})
    path = quads_gltf(tmp_path / "two.glb", [material, {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 0.3, 0.9]}}],
                      [CHECKER, SPECULAR_GLOSSINESS])
    objects = {obj.name: obj for obj in model_objects(path)}
    m = objects["quad0"].material
    assert isinstance(m, SpecularGlossiness) and isinstance(objects["quad1"].material, Pbr)
    assert (m.diffuse, m.base_alpha, m.specular, m.glossiness) == ((0.8, 0.5, 0.3), 0.9, (0.5, 1.0, 0.75), 0.8)
    np.testing.assert_array_equal(m.diffuse_texture.pixels, CHECKER)
    np.testing.assert_array_equal(m.specular_glossiness_texture.pixels, SPECULAR_GLOSSINESS)
    assert not [w for w in recwarn if EXTENSION in str(w.message)]  # read, not approximated


def test_its_defaults_are_the_extensions(tmp_path):
    (obj,) = model_objects(quad_gltf(tmp_path / "q.glb", specular_glossiness_material()))
    assert obj.material == SpecularGlossiness()  # diffuse 1, specular 1, glossiness 1
    assert obj.material.gpu().color == (0.0, 0.0, 0.0)  # all of it specular: c_diff = 0


def test_the_gbuffer_holds_its_textured_values(tmp_path, gl_ctx):
    """Per texel: specular = factor x the sRGB-decoded RGB, GGX alpha = (1 - factor x the
    linear A)², albedo = diffuse x (1 - max(specular)). A 2x2 image of 8-texel cells on the
    quad: each cell's centre pixel holds its values (filtering is flat there)."""
    white = np.full((2, 2, 3), 255, np.uint8)
    material = specular_glossiness_material(**FACTORS, diffuseTexture={"index": 0},
                                            specularGlossinessTexture={"index": 1})
    cells = np.repeat(np.repeat(SPECULAR_GLOSSINESS, 8, axis=0), 8, axis=1)  # flat about each cell's centre
    scene = Scene(CAMERA, WHITE, model_objects(quad_gltf(tmp_path / "q.glb", material, [white, cells])))
    renderer = Renderer(scene, gl_ctx)
    try:
        specular, albedo = gbuffer_target(renderer, "specular"), gbuffer_target(renderer, "albedo")
        ggx_alpha = gbuffer_target(renderer, "material")[..., 1]
        position = gbuffer_target(renderer, "position")
    finally:
        renderer.release()
    size = specular.shape[0]
    for row in range(2):
        for col in range(2):
            # The cell's centre, uv ((col + 0.5) / 2, (row + 0.5) / 2), is the quad's point
            # (u, 1 - v): find the pixel nearest it.
            target = np.array([(col + 0.5) / 2, 1.0 - (row + 0.5) / 2])
            j, i = np.unravel_index(np.argmin(np.linalg.norm(position[..., :2] - target, axis=-1)
                                              + 10 * (position[..., 3] == 0)), (size, size))
            code = SPECULAR_GLOSSINESS[row, col].astype(np.float64)
            expected_specular = np.asarray(FACTORS["specularFactor"]) * srgb_decode(code[:3])
            np.testing.assert_allclose(specular[j, i, :3], expected_specular, atol=2e-3)
            rough = 1.0 - FACTORS["glossinessFactor"] * code[3] / 255.0
            np.testing.assert_allclose(ggx_alpha[j, i], max(rough * rough, 1e-3), atol=2e-3)
            expected_albedo = np.asarray(FACTORS["diffuseFactor"][:3]) * (1.0 - expected_specular.max())
            np.testing.assert_allclose(albedo[j, i, :3], expected_albedo, atol=2e-3)


EXACT_CASES = {
    # specular 0.04: pbr of base colour 0.96 x diffuse, metallic 0
    "dielectric": (SpecularGlossiness(diffuse=(0.8, 0.5, 0.3), specular=(0.04, 0.04, 0.04), glossiness=0.6),
                   Pbr(base_color=(0.768, 0.48, 0.288), metallic=0.0, roughness=0.4)),
    # a black diffuse: pbr of base colour the specular, metallic 1
    "metal": (SpecularGlossiness(diffuse=(0.0, 0.0, 0.0), specular=(0.9, 0.6, 0.3), glossiness=0.7),
              Pbr(base_color=(0.9, 0.6, 0.3), metallic=1.0, roughness=0.3)),
}


@pytest.mark.parametrize("case", list(EXACT_CASES))
def test_where_the_conversion_is_exact_it_renders_as_that_pbr(gl_ctx, case):
    """The two materials render the same image (float32 rounding apart), glossy sky and sun
    included, and their numpy BSDFs agree."""
    specular_glossiness, pbr = EXACT_CASES[case]
    from test_materials_gl import with_material
    from test_samplers_gl import ground_scene
    images = []
    for material in (specular_glossiness, pbr):
        renderer = Renderer(with_material(ground_scene(ASSETS_DIR / "env" / "clear_sky.exr"), material), gl_ctx)
        images.append(renderer.render("fs-product", spp=16, seed=3, pixel_filter="center", aa=1))
        renderer.release()
    assert images[0].max() > 0.05
    np.testing.assert_allclose(images[0], images[1], rtol=2e-4, atol=1e-6)
    normal, wo = np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.0, 0.8])
    wi = np.random.default_rng(2).normal(size=(256, 3))
    wi = wi / np.linalg.norm(wi, axis=1, keepdims=True) * np.where(np.random.default_rng(3).random((256, 1)) < 0.5, 1, -1)
    a, b = Bsdf.at(specular_glossiness.gpu(), normal, wo), Bsdf.at(pbr.gpu(), normal, wo)
    np.testing.assert_allclose(a.eval(wi), b.eval(wi), rtol=1e-12, atol=1e-15)
    assert a.diffuse_probability == pytest.approx(b.diffuse_probability, rel=1e-12)
    converted = specular_glossiness_as_pbr(specular_glossiness)  # the Mitsuba export's
    np.testing.assert_allclose(converted.base_color, pbr.base_color, atol=1e-12)
    assert converted.metallic == pytest.approx(pbr.metallic, abs=1e-12)


def test_scene_files_save_and_export_keep_it(tmp_path):
    """A scene file's `material = "specular_glossiness"` with its keys and textures; saved and
    read again the same; exported to Mitsuba approximately, with a warning."""
    from PIL import Image
    Image.fromarray(SPECULAR_GLOSSINESS).save(tmp_path / "sg.png")
    quad_gltf(tmp_path / "quad.glb", None)
    (tmp_path / "s.toml").write_text(
        '[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "quad.glb"\nmaterial = "specular_glossiness"\n'
        'diffuse = [0.8, 0.5, 0.3]\nspecular = [0.5, 1.0, 0.75]\nglossiness = 0.8\n'
        'specular_glossiness_texture = "sg.png"\n')
    scene = load_scene(tmp_path / "s.toml")
    m = scene.objects[0].material
    assert isinstance(m, SpecularGlossiness) and m.glossiness == 0.8
    np.testing.assert_array_equal(m.specular_glossiness_texture.pixels, SPECULAR_GLOSSINESS)
    (tmp_path / "saved").mkdir()
    save_scene(scene, tmp_path / "saved" / "s.toml")
    again = load_scene(tmp_path / "saved" / "s.toml").objects[0].material
    assert (again.diffuse, again.specular, again.glossiness) == (m.diffuse, m.specular, m.glossiness)
    np.testing.assert_array_equal(again.specular_glossiness_texture.pixels, SPECULAR_GLOSSINESS)
    with pytest.warns(UserWarning, match="specular-glossiness material is exported approximately"):
        export_mitsuba(scene, tmp_path / "m.xml", spp=4)


def test_a_cut_out_specular_glossiness_surface_has_holes_for_shadows(gl_ctx):
    """Its coverage is its diffuse texture's alpha, as a pbr's is its base colour's: the
    mask card of test_alpha, made specular-glossiness, lights the ground through its holes."""
    from test_alpha import CAMERA as CARD_CAMERA, LAMP, NIGHT, QUADRANTS, assert_lit_through_the_holes, card, ground
    masked = SpecularGlossiness(diffuse=(0.8, 0.8, 0.8), specular=(0.04, 0.04, 0.04), glossiness=0.2,
                                diffuse_texture=Texture(QUADRANTS), alpha_mode="mask")
    renderer = Renderer(Scene(CARD_CAMERA, NIGHT, (ground(), card(masked)), (LAMP,)), gl_ctx)
    try:
        image = renderer.render("fs-product", 16, aa=1, pixel_filter="center")
        aovs = renderer.aovs(["position", "object"])
    finally:
        renderer.release()
    assert_lit_through_the_holes(image, aovs)
