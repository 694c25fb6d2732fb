"""What fsgl reads from a glTF's JSON itself (fsgl/gltf_json.py): the samplers' wrap
modes, normalTexture.scale and the exact base colour factor, which trimesh drops; and
today's values (trimesh's) wherever the glTF material cannot be told for sure."""

from __future__ import annotations

import json

import numpy as np
import pytest
from trimesh.visual.material import PBRMaterial

from fsgl.gltf_json import read_json, read_materials
from fsgl.materials import Pbr
from fsgl.model import model_objects
from gltf_files import CHECKER, quad_gltf, quads_gltf

NORMAL = np.array([[[128, 128, 255]]], np.uint8)
MR = np.array([[[0, 64, 255]]], np.uint8)
EMISSIVE = np.array([[[255, 128, 0]]], np.uint8)
CLAMP, MIRROR, REPEAT = 33071, 33648, 10497
# Sampler 0: clamp_to_edge along s, mirrored_repeat along t; sampler 1: mirrored both ways.
SAMPLERS = [{"wrapS": CLAMP, "wrapT": MIRROR}, {"wrapS": MIRROR, "wrapT": MIRROR}]
TRIMESH_03 = round(0.3 * 255) / 255  # 0.3 as trimesh keeps it: 77/255, not 0.3


def material(name: str | None = "m", base: float = 0.3, scale: float = 0.5) -> dict:
    """A glTF material ``name`` of base colour factor ``base`` and normal scale ``scale``;
    its textures are 0 to 3 (base colour, metallic-roughness, normal, emissive)."""
    m = {"pbrMetallicRoughness": {"baseColorFactor": [base, base, base, 1.0], "metallicFactor": 0.1,
                                  "roughnessFactor": 0.6, "baseColorTexture": {"index": 0},
                                  "metallicRoughnessTexture": {"index": 1}},
         "normalTexture": {"index": 2, "scale": scale}, "emissiveTexture": {"index": 3},
         "emissiveFactor": [0.25, 0.25, 0.25]}
    return m if name is None else {"name": name, **m}


IMAGES = [CHECKER, MR, NORMAL, EMISSIVE]
TEXTURE_SAMPLERS = [0, None, 1, 0]  # texture 1 has no sampler: repeat


def pbr_of(path) -> list[Pbr]:
    """The objects' materials, by object name."""
    materials = [obj.material for obj in sorted(model_objects(path), key=lambda o: o.name)]
    assert all(isinstance(m, Pbr) for m in materials)
    return materials


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_wrap_modes_normal_scale_and_exact_factors_come_from_the_file(tmp_path, suffix):
    path = quad_gltf(tmp_path / f"q{suffix}", material(), IMAGES, samplers=SAMPLERS,
                     texture_samplers=TEXTURE_SAMPLERS)
    (m,) = pbr_of(path)
    assert m.base_color == (0.3, 0.3, 0.3)  # the file's float, not 77/255
    assert (m.metallic, m.roughness, m.emissive, m.normal_scale) == (0.1, 0.6, (0.25, 0.25, 0.25), 0.5)
    assert m.base_color_texture.wrap == ("clamp_to_edge", "mirrored_repeat")
    assert m.metallic_roughness_texture.wrap == ("repeat", "repeat")
    assert m.normal_texture.wrap == ("mirrored_repeat", "mirrored_repeat")
    assert m.emissive_texture.wrap == ("clamp_to_edge", "mirrored_repeat")
    np.testing.assert_array_equal(m.base_color_texture.pixels, CHECKER)  # the pixels stay trimesh's


def test_one_image_under_two_samplers_is_two_textures_and_under_one_sampler_one(tmp_path):
    m = material()
    m["emissiveTexture"] = {"index": 0}             # base colour's texture: same image, same sampler
    m["normalTexture"] = {"index": 1, "scale": 2.0}  # the same image under sampler 1
    path = quad_gltf(tmp_path / "q.gltf", m, [CHECKER, MR], samplers=SAMPLERS)
    gltf = json.loads(path.read_text())
    gltf["textures"] = [{"source": 0, "sampler": 0}, {"source": 0, "sampler": 1}, {"source": 1}]
    m["pbrMetallicRoughness"]["metallicRoughnessTexture"] = {"index": 2}
    gltf["materials"] = [m]
    path.write_text(json.dumps(gltf))
    (pbr,) = pbr_of(path)
    assert pbr.emissive_texture is pbr.base_color_texture
    assert pbr.normal_texture is not pbr.base_color_texture
    assert pbr.normal_texture.wrap == ("mirrored_repeat", "mirrored_repeat") and pbr.normal_scale == 2.0
    np.testing.assert_array_equal(pbr.normal_texture.pixels, pbr.base_color_texture.pixels)


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_named_materials_each_get_their_own_values(tmp_path, suffix):
    """Two quads whose materials differ in every refined value: each object gets its own,
    matched by name (trimesh keeps no material index)."""
    b = material("b", base=0.7, scale=-1.5)
    b["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 3}  # a texture without a sampler
    path = quads_gltf(tmp_path / f"two{suffix}", [material("a"), b], IMAGES, samplers=SAMPLERS,
                      texture_samplers=[0, None, 1, None])
    first, second = pbr_of(path)
    assert (first.base_color, first.normal_scale) == ((0.3, 0.3, 0.3), 0.5)
    assert (second.base_color, second.normal_scale) == ((0.7, 0.7, 0.7), -1.5)
    assert first.base_color_texture.wrap == ("clamp_to_edge", "mirrored_repeat")
    assert second.base_color_texture.wrap == ("repeat", "repeat")


@pytest.mark.parametrize("names", [(None, None), ("same", "same")], ids=["unnamed", "shared-name"])
def test_ambiguous_materials_keep_trimeshs_values(tmp_path, names):
    """Unnamed materials, or two of one name, cannot be told apart in what trimesh keeps:
    today's values (8-bit base colour, repeat, normal scale 1) rather than a guess."""
    materials = [material(names[0]), material(names[1], base=0.3, scale=3.0)]
    path = quads_gltf(tmp_path / "two.gltf", materials, IMAGES, samplers=SAMPLERS, texture_samplers=TEXTURE_SAMPLERS)
    for m in pbr_of(path):
        assert m.base_color == (TRIMESH_03,) * 3 and m.normal_scale == 1.0
        assert (m.metallic, m.roughness) == (0.1, 0.6)  # trimesh keeps these exactly anyway
        assert all(t.wrap == ("repeat", "repeat") for t in m.gpu_textures().values())


def test_the_only_material_is_matched_named_or_not(tmp_path):
    (m,) = pbr_of(quad_gltf(tmp_path / "q.gltf", material(None), IMAGES, samplers=SAMPLERS,
                            texture_samplers=TEXTURE_SAMPLERS))
    assert m.base_color == (0.3, 0.3, 0.3) and m.normal_scale == 0.5
    assert m.base_color_texture.wrap == ("clamp_to_edge", "mirrored_repeat")


@pytest.mark.parametrize("breakage", ["wrap-enum", "sampler-index", "scale-string", "texture-index"])
def test_a_malformed_material_keeps_trimeshs_values(tmp_path, breakage):
    """JSON that trimesh reads (it ignores samplers and scales) but that fsgl cannot: the
    material stays as trimesh gave it, silently."""
    m, samplers, texture_samplers = material(), [dict(s) for s in SAMPLERS], list(TEXTURE_SAMPLERS)
    if breakage == "wrap-enum":
        samplers[0]["wrapS"] = 1234
    elif breakage == "sampler-index":
        texture_samplers[0] = 7
    elif breakage == "scale-string":
        m["normalTexture"]["scale"] = "half"
    elif breakage == "texture-index":
        m["normalTexture"]["index"] = 9  # past the textures: trimesh leaves the normal map out
    path = quad_gltf(tmp_path / "q.gltf", m, IMAGES, samplers=samplers, texture_samplers=texture_samplers)
    (pbr,) = pbr_of(path)
    assert pbr.base_color == (TRIMESH_03,) * 3 and pbr.normal_scale == 1.0
    assert all(t.wrap == ("repeat", "repeat") for t in pbr.gpu_textures().values())


def test_a_name_match_whose_factors_disagree_is_no_match(tmp_path):
    """The guard against matching the wrong material (or one an extension rewrote): trimesh's
    factors must be the glTF material's."""
    path = quads_gltf(tmp_path / "two.gltf", [material("a"), material("b", base=0.7)], IMAGES)
    materials = read_materials(path)
    assert materials.matching(PBRMaterial(name="b", baseColorFactor=[0.7, 0.7, 0.7, 1.0], metallicFactor=0.1,
                                          roughnessFactor=0.6, emissiveFactor=[0.25, 0.25, 0.25])).name == "b"
    assert materials.matching(PBRMaterial(name="b", baseColorFactor=[0.3, 0.3, 0.3, 1.0], metallicFactor=0.1,
                                          roughnessFactor=0.6, emissiveFactor=[0.25, 0.25, 0.25])) is None
    assert materials.matching(PBRMaterial(name="c")) is None


def test_unreadable_json_is_none(tmp_path):
    cases = {"bad.gltf": b"{not json", "list.gltf": b"[1, 2]", "short.glb": b"glTF\x02\x00\x00\x00",
             "bin-first.glb": b"glTF" + bytes(8) + b"\x04\x00\x00\x00BIN\x00{}  ",
             "truncated.glb": b"glTF" + bytes(8) + b"\x40\x00\x00\x00JSON{}",
             "latin1.gltf": '{"a": "\u00e9"}'.encode("latin-1")}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        assert read_json(tmp_path / name) is None, name
        assert read_materials(tmp_path / name) is None, name
    assert read_json(tmp_path / "missing.gltf") is None
    (tmp_path / "bad-materials.gltf").write_text('{"materials": {"name": "m"}}')
    assert read_materials(tmp_path / "bad-materials.gltf") is None
