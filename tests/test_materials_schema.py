"""The [[object]] material keys of scene files (fsgl/scene.py) and their --save-scene round
trip (fsgl/scene_writer.py): same kind, same values, same textures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fsgl
from fsgl.errors import FsglError
from fsgl.materials import Conductor, Diffuse, Pbr, Texture
from fsgl.mesh import Mesh
from fsgl.scene import Environment, Scene, SceneObject, load_scene
from fsgl.scene_writer import _ply_bytes, save_scene
from gltf_files import CHECKER, QUAD_FACES, QUAD_POSITIONS, QUAD_UVS, png_bytes

HEAD = '[environment]\nconstant = [1.0, 1.0, 1.0]\n[[object]]\nmesh = "quad.ply"\n'
QUAD = Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=QUAD_UVS)


def scene_with(tmp_path: Path, keys: str, mesh: Mesh = QUAD) -> Path:
    (tmp_path / "quad.ply").write_bytes(_ply_bytes(mesh))
    (tmp_path / "tex.png").write_bytes(png_bytes(CHECKER))
    path = tmp_path / "scene.toml"
    path.write_text(HEAD + keys)
    return path


def material_of(tmp_path: Path, keys: str):
    obj = load_scene(scene_with(tmp_path, keys)).objects[0]
    return obj.material, obj


def test_old_scenes_have_no_material_and_their_albedo(tmp_path):
    material, obj = material_of(tmp_path, "albedo = [0.1, 0.2, 0.3]\n")
    assert material is None and obj.bsdf == Diffuse((0.1, 0.2, 0.3))


def test_each_kind_with_its_defaults(tmp_path):
    assert material_of(tmp_path, 'material = "diffuse"\n')[0] == Diffuse()
    assert material_of(tmp_path, 'material = "conductor"\n')[0] == Conductor(0.2, (0.9, 0.9, 0.9))
    assert material_of(tmp_path, 'material = "pbr"\n')[0] == Pbr()
    conductor, obj = material_of(tmp_path, 'material = "conductor"\nalpha = 0.05\nspecular = [1, 0.8, 0.3]\n')
    assert conductor == Conductor(0.05, (1.0, 0.8, 0.3)) and obj.albedo == (1.0, 0.8, 0.3)
    pbr, _ = material_of(tmp_path, 'material = "pbr"\nbase_color = [0.5, 0.5, 0.1]\nmetallic = 1\n'
                                   'roughness = 0.25\nemissive = [4, 2, 0]\nnormal_scale = -0.5\n')
    assert pbr == Pbr((0.5, 0.5, 0.1), 1.0, 0.25, (4.0, 2.0, 0.0), normal_scale=-0.5)


def test_texture_keys_are_files_beside_the_scene_or_tables_with_wrap_modes(tmp_path):
    pbr, _ = material_of(tmp_path, 'material = "pbr"\nbase_color_texture = "tex.png"\n'
                                   'normal_texture = {path = "tex.png", wrap = ["clamp_to_edge", "mirrored_repeat"]}\n'
                                   'emissive_texture = {path = "tex.png"}\n')
    np.testing.assert_array_equal(pbr.base_color_texture.pixels, CHECKER)
    assert pbr.base_color_texture.source == tmp_path / "tex.png" and pbr.base_color_texture.wrap == ("repeat", "repeat")
    assert pbr.normal_texture.wrap == ("clamp_to_edge", "mirrored_repeat")
    assert pbr.emissive_texture is pbr.base_color_texture  # the same file and wrap: read once
    diffuse, obj = material_of(tmp_path, 'albedo_texture = "tex.png"\nalbedo = [0.5, 0.5, 0.5]\n')
    assert diffuse == Diffuse((0.5, 0.5, 0.5), diffuse.albedo_texture) and obj.albedo == (0.5, 0.5, 0.5)


@pytest.mark.parametrize("keys, message", [
    ('material = "gold"\n', r"unknown material gold \(known: diffuse, conductor, pbr, unlit, specular_glossiness\)"),
    ('material = "diffuse"\nalpha = 0.3\n', 'alpha is not a key of material "diffuse"; its keys: albedo, albedo_texture'),
    ("metallic = 0.5\nroughness = 0.5\n", r'metallic, roughness are not keys of material "diffuse" \(the default\)'),
    ('material = "pbr"\nalbedo = [1, 1, 1]\n', "albedo is not a key of material \"pbr\"; its keys: base_color, metallic"),
    ('material = "conductor"\nalpha = 0\n', "alpha must be a number in \\[0.001, 1\\]"),
    ('material = "conductor"\nalpha = 2\n', "alpha must be a number in"),
    ('material = "pbr"\nemissive = [-1, 0, 0]\n', "emissive must be three finite numbers >= 0"),
    ('material = "pbr"\nbase_color = [1, 1]\n', "base_color: expected three numbers"),
    ('material = "pbr"\nmetallic = "shiny"\n', "metallic: expected int/float"),
    ('material = 3\n', "material: expected str"),
    ('material = "pbr"\nnormal_texture = "missing.png"\n', "texture file not found: .*missing.png"),
    ('material = "pbr"\nnormal_texture = {file = "tex.png"}\n', "unknown key file"),
    ('material = "pbr"\nnormal_texture = {path = "tex.png", wrap = ["clamp"]}\n', "wrap must be two of repeat"),
    ('material = "pbr"\nnormal_texture = ""\n', "is not a file name"),
    ('material = "pbr"\nnormal_texture = "quad.ply"\n', "cannot read texture"),
])
def test_bad_material_keys_are_one_line_errors(tmp_path, keys, message):
    with pytest.raises(FsglError, match=message) as info:
        load_scene(scene_with(tmp_path, keys))
    assert "\n" not in str(info.value)


def test_a_texture_on_a_mesh_without_uvs_is_dropped_with_a_warning(tmp_path):
    path = scene_with(tmp_path, 'material = "pbr"\nbase_color_texture = "tex.png"\nmetallic = 0.5\n',
                      Mesh.create(QUAD_POSITIONS, QUAD_FACES))
    with pytest.warns(UserWarning, match="no texture coordinates; base_color_texture dropped"):
        obj = load_scene(path).objects[0]
    assert obj.material == Pbr(metallic=0.5)


def same_materials(before: Scene, after: Scene) -> None:
    for a, b in zip(before.objects, after.objects):
        assert type(a.material) is type(b.material) and a.bsdf.kind == b.bsdf.kind
        assert a.bsdf.gpu() == b.bsdf.gpu()
        if isinstance(a.material, Pbr):
            assert a.material.normal_scale == b.material.normal_scale
        ta, tb = a.bsdf.gpu_textures(), b.bsdf.gpu_textures()
        assert set(ta) == set(tb)
        for slot in ta:
            assert ta[slot].pixels.dtype == tb[slot].pixels.dtype and ta[slot].wrap == tb[slot].wrap
            np.testing.assert_array_equal(ta[slot].pixels, tb[slot].pixels)
        np.testing.assert_array_equal(a.world_mesh().uvs, b.world_mesh().uvs)
        np.testing.assert_array_equal(a.world_mesh().tangents, b.world_mesh().tangents)


def test_save_scene_round_trips_materials_and_in_memory_textures(tmp_path):
    rgba = np.dstack([CHECKER, np.array([[0, 255], [128, 7]], np.uint8)])  # colour under alpha 0 kept
    deep = np.arange(12, dtype=np.uint16).reshape(2, 2, 3) * 5001
    hdr = np.linspace(0, 20, 12, dtype=np.float32).reshape(2, 2, 3)
    shared = Texture(rgba, wrap=("clamp_to_edge", "mirrored_repeat"))
    pbr = Pbr((0.1, 0.2, 0.3), 0.25, 0.6, (3.0, 2.0, 1.5), base_color_texture=shared,
              metallic_roughness_texture=Texture(deep), normal_texture=Texture(CHECKER[..., :1]),
              emissive_texture=Texture(hdr), normal_scale=0.75)
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "tex.png").write_bytes(png_bytes(CHECKER))
    from fsgl.materials.textures import read_texture
    from_file = read_texture(tmp_path / "src" / "tex.png")
    objects = (SceneObject(QUAD, albedo=pbr.base_color, name="pbr", material=pbr),
               SceneObject(QUAD, np.diag([2.0, 1.0, -1.0, 1.0]), name="mirrored conductor", material=Conductor(0.01)),
               SceneObject(QUAD, name="shared", material=Diffuse((0.3, 0.3, 0.3), shared)),
               SceneObject(QUAD, name="file", material=Diffuse(albedo_texture=from_file)),
               SceneObject(QUAD, albedo=(0.2, 0.4, 0.6), name="plain"))
    scene = Scene(fsgl.Camera(), Environment(constant=(1.0, 1.0, 1.0)), objects)
    out = tmp_path / "out"
    out.mkdir()
    files = save_scene(scene, out / "s.toml")
    names = sorted(f.name for f in files)
    assert "s.pbr.base_color.png" in names and "s.pbr.metallic_roughness.png" in names
    assert "s.pbr.emissive.exr" in names and "s.shared.albedo.png" not in names  # shared: written once
    text = (out / "s.toml").read_text()
    assert 'base_color_texture = {path = "s.pbr.base_color.png", wrap = ["clamp_to_edge", "mirrored_repeat"]}' in text
    assert f'albedo_texture = "{(tmp_path / "src" / "tex.png").as_posix()}"' in text  # a file is referred to
    loaded = fsgl.load_scene(out / "s.toml")
    same_materials(scene, loaded)
    assert loaded.objects[-1].material is None and loaded.objects[-1].albedo == (0.2, 0.4, 0.6)
    assert loaded.objects[0].material.base_color_texture is loaded.objects[2].material.albedo_texture
    # And again: a saved scene saves to the same text.
    save_scene(loaded, out / "t.toml")
    assert (out / "t.toml").read_text().replace("t.", "s.") == text
