"""Materials from model files (fsgl.model: glTF -> Pbr, OBJ/MTL -> Diffuse) and texture
files and limits (fsgl/materials/textures.py). No GL: what the loaders make of the files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from fsgl.errors import FsglError
from fsgl.materials import Conductor, Diffuse, Pbr, Texture
from fsgl.materials.textures import (MAX_TEXTURE_BYTES, MAX_TEXTURE_SIDE, check_texture_memory, read_texture,
                                     texture_from_pil, write_texture)
from fsgl.mesh import Mesh
from fsgl.model import model_objects, scene_from_model
from fsgl.scene import SceneObject
from gltf_files import CHECKER, QUAD_FACES, QUAD_POSITIONS, QUAD_UVS, png_bytes, quad_gltf, quad_obj

MR = np.array([[[0, 64, 255], [0, 200, 0]]], np.uint8)  # B metallic, G roughness
NORMAL = np.array([[[128, 128, 255]]], np.uint8)
EMISSIVE = np.array([[[10, 20, 30], [40, 50, 60]], [[70, 80, 90], [100, 110, 120]]], np.uint8)
FULL = {"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 1.0], "metallicFactor": 0.3,
                                 "roughnessFactor": 0.7, "baseColorTexture": {"index": 0},
                                 "metallicRoughnessTexture": {"index": 1}},
        "normalTexture": {"index": 2}, "emissiveTexture": {"index": 3}, "emissiveFactor": [1.0, 0.5, 0.0]}


def only_object(path):
    (obj,) = model_objects(path)
    return obj


def texel(texture: Texture, uv: np.ndarray) -> np.ndarray:
    """Nearest-texel lookup as a renderer samples texture(image, uv), the image uploaded
    top row first: uv (0, 0) is the top-left texel."""
    h, w = texture.pixels.shape[:2]
    col = np.clip((uv[..., 0] * w).astype(int), 0, w - 1)
    row = np.clip((uv[..., 1] * h).astype(int), 0, h - 1)
    return texture.pixels[row, col]


def test_a_gltf_material_becomes_pbr_with_its_factors_and_textures(tmp_path):
    obj = only_object(quad_gltf(tmp_path / "q.gltf", FULL, [CHECKER, MR, NORMAL, EMISSIVE]))
    m = obj.material
    assert isinstance(m, Pbr) and obj.bsdf is m
    np.testing.assert_allclose(m.base_color, (0.5, 0.25, 1.0), atol=0.5 / 255)  # trimesh keeps 8 bits
    assert (m.metallic, m.roughness, m.emissive) == (0.3, 0.7, (1.0, 0.5, 0.0))
    assert obj.albedo == m.base_color  # for the code that reads only albedo
    for texture, pixels in ((m.base_color_texture, CHECKER), (m.metallic_roughness_texture, MR),
                            (m.normal_texture, NORMAL), (m.emissive_texture, EMISSIVE)):
        assert texture.pixels.dtype == np.uint8 and texture.wrap == ("repeat", "repeat")
        np.testing.assert_array_equal(texture.pixels, pixels)  # row 0 the image's top
    assert set(m.gpu_textures()) == {"color", "metallic_roughness", "normal", "emission"}


def test_uv_origin_samples_the_images_top_left_texel(tmp_path):
    obj = only_object(quad_gltf(tmp_path / "q.gltf", FULL, [CHECKER, MR, NORMAL, EMISSIVE]))
    mesh, texture = obj.mesh, obj.material.base_color_texture
    corner_colours = {tuple(p): tuple(texel(texture, uv * 0.999 + 0.0005)) for p, uv in zip(mesh.vertices, mesh.uvs)}
    assert corner_colours[(0, 1, 0)] == (255, 0, 0)      # the quad's top-left: the image's top-left (red)
    assert corner_colours[(1, 1, 0)] == (0, 255, 0)      # top-right: green
    assert corner_colours[(0, 0, 0)] == (0, 0, 255)      # bottom-left: blue
    assert corner_colours[(1, 0, 0)] == (255, 255, 255)  # bottom-right: white


def test_absent_gltf_factors_take_the_specifications_defaults(tmp_path):
    m = only_object(quad_gltf(tmp_path / "q.gltf", {"pbrMetallicRoughness": {}})).material
    assert m == Pbr(base_color=(1.0, 1.0, 1.0), metallic=1.0, roughness=1.0)
    no_material = only_object(quad_gltf(tmp_path / "n.gltf", None))
    assert no_material.material is None and no_material.bsdf == Diffuse()


def test_one_gltf_image_used_twice_is_one_texture(tmp_path):
    material = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}, "emissiveTexture": {"index": 0}}
    m = only_object(quad_gltf(tmp_path / "q.gltf", material, [CHECKER])).material
    assert m.base_color_texture is m.emissive_texture


def test_textures_on_a_mesh_without_uvs_are_dropped_with_a_warning(tmp_path):
    path = quad_gltf(tmp_path / "q.gltf", FULL, [CHECKER, MR, NORMAL, EMISSIVE], uvs=None)
    with pytest.warns(UserWarning, match="no texture coordinates; base_color_texture, metallic_roughness"):
        obj = only_object(path)
    assert obj.material.gpu_textures() == {} and obj.material.metallic == 0.3


def test_an_obj_mtl_gives_diffuse_with_its_kd_and_map_kd(tmp_path):
    obj = only_object(quad_obj(tmp_path, "newmtl m\nKd 0.25 0.5 0.125\nmap_Kd tex.png\n", CHECKER))
    m = obj.material
    assert isinstance(m, Diffuse) and m.albedo == (0.25, 0.5, 0.125)  # exact: trimesh keeps the numbers
    assert m.albedo_texture.source == tmp_path / "tex.png"  # read by fsgl, so --save-scene refers to it
    np.testing.assert_array_equal(m.albedo_texture.pixels, CHECKER)
    top_left = obj.mesh.vertices[np.all(obj.mesh.uvs == 0, axis=1)]
    np.testing.assert_array_equal(top_left, [[0, 1, 0]])
    assert only_object(quad_obj(tmp_path, "newmtl m\nKd 0.5 0.5 0.5\n")).material == Diffuse((0.5, 0.5, 0.5))
    assert only_object(quad_obj(tmp_path, None)).material is None


def test_a_model_scene_keeps_the_materials(tmp_path):
    scene = scene_from_model(quad_gltf(tmp_path / "q.gltf", FULL, [CHECKER, MR, NORMAL, EMISSIVE]))
    assert isinstance(scene.objects[0].bsdf, Pbr) and scene.objects[-1].name == "ground"


# -- texture files ------------------------------------------------------------------------------


def write_image(path, pixels: np.ndarray, fmt) -> None:
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    spec.attribute("oiio:UnassociatedAlpha", 1)  # write the alpha channel as given
    assert out.open(str(path), spec)
    assert out.write_image(pixels) and out.close()


def test_texture_files_keep_their_pixel_type(tmp_path):
    (tmp_path / "a.png").write_bytes(png_bytes(CHECKER))
    texture = read_texture(tmp_path / "a.png", ("clamp_to_edge", "repeat"))
    np.testing.assert_array_equal(texture.pixels, CHECKER)
    assert texture.source == tmp_path / "a.png" and texture.wrap == ("clamp_to_edge", "repeat")
    deep = (np.arange(24, dtype=np.uint16).reshape(2, 3, 4) * 2000)
    write_image(tmp_path / "d.png", deep, oiio.UINT16)
    np.testing.assert_array_equal(read_texture(tmp_path / "d.png").pixels, deep)
    hdr = np.linspace(0, 4, 12, dtype=np.float32).reshape(2, 2, 3)
    write_image(tmp_path / "h.exr", hdr, oiio.FLOAT)
    np.testing.assert_array_equal(read_texture(tmp_path / "h.exr").pixels, hdr)
    grey = np.full((3, 5, 3), 77, np.uint8)
    write_image(tmp_path / "g.jpg", grey, oiio.UINT8)
    jpeg = read_texture(tmp_path / "g.jpg").pixels
    assert jpeg.dtype == np.uint8 and jpeg.shape == (3, 5, 3) and np.abs(jpeg.astype(int) - 77).max() <= 2


@pytest.mark.parametrize("pixels", [CHECKER, CHECKER[..., :1], np.dstack([CHECKER, CHECKER[..., :1]]),
                                    np.arange(12, dtype=np.uint16).reshape(2, 2, 3) * 5000,
                                    np.linspace(-1, 9, 8, dtype=np.float32).reshape(2, 2, 2)])
def test_written_textures_read_back_exactly(tmp_path, pixels):
    texture = Texture(pixels)
    suffix = ".exr" if pixels.dtype == np.float32 else ".png"
    write_texture(tmp_path / f"t{suffix}", texture)
    back = read_texture(tmp_path / f"t{suffix}")
    assert back.pixels.dtype == texture.pixels.dtype
    np.testing.assert_array_equal(back.pixels, texture.pixels)


def test_bad_texture_files_are_one_line_errors(tmp_path):
    with pytest.raises(FsglError, match="texture file not found"):
        read_texture(tmp_path / "none.png")
    (tmp_path / "bad.png").write_bytes(png_bytes(CHECKER)[:40])
    with pytest.raises(FsglError, match="cannot read texture") as info:
        read_texture(tmp_path / "bad.png")
    assert "\n" not in str(info.value)
    (tmp_path / "text.png").write_text("not an image")
    with pytest.raises(FsglError, match="cannot read texture"):
        read_texture(tmp_path / "text.png")


def test_pil_modes_become_uint8_uint16_or_float():
    from PIL import Image
    assert texture_from_pil(Image.fromarray(CHECKER), "t").pixels.shape == (2, 2, 3)
    palette = Image.fromarray(CHECKER).convert("P")
    np.testing.assert_array_equal(texture_from_pil(palette, "t").pixels, CHECKER)
    sixteen = Image.fromarray(np.array([[0, 65535]], np.uint16))
    assert texture_from_pil(sixteen, "t").pixels.dtype == np.uint16
    assert texture_from_pil(Image.fromarray(np.ones((2, 2), np.float32)), "t").pixels.dtype == np.float32


# -- limits -----------------------------------------------------------------------------------------


def textured(texture: Texture) -> SceneObject:
    mesh = Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=QUAD_UVS)
    return SceneObject(mesh, material=Pbr(base_color_texture=texture, emissive_texture=texture))


def test_texture_memory_counts_each_texture_once_and_refuses_past_the_limit():
    big = Texture(np.zeros((1024, 1024, 3), np.uint8))
    other = Texture(np.zeros((1024, 1024, 3), np.uint8))
    objects = [textured(big), textured(big), SceneObject(textured(big).mesh, material=Conductor())]
    assert check_texture_memory(objects) == big.nbytes == 1024 * 1024 * 4 * 4 // 3
    assert check_texture_memory(objects + [textured(other)]) == 2 * big.nbytes
    with pytest.raises(FsglError, match=r"2 textures need 0.01 GiB .*limit of 0.01 GiB; use smaller") as info:
        check_texture_memory(objects + [textured(other)], limit=big.nbytes + 1)
    assert "\n" not in str(info.value)
    assert MAX_TEXTURE_BYTES == 2 << 30


def test_a_texture_larger_than_the_side_limit_is_refused():
    wide = Texture(np.broadcast_to(np.zeros((1, 1, 1), np.uint8), (1, MAX_TEXTURE_SIDE + 1, 1)))
    with pytest.raises(FsglError, match=f"larger than the {MAX_TEXTURE_SIDE}x{MAX_TEXTURE_SIDE}"):
        check_texture_memory([textured(wide)])
    narrow = Texture(np.broadcast_to(np.zeros((1, 1, 1), np.uint8), (1, 20000, 1)), source=Path("wide.png"))
    with pytest.raises(FsglError, match=r"^texture wide.png: 20000x1 pixels, larger than the 16384x16384 a "
                                        r"texture may be on llvmpipe"):
        check_texture_memory([textured(narrow)], side=16384, where=" on llvmpipe")
