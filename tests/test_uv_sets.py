"""A second texture coordinate set: glTF's TEXCOORD_1 and a texture's ``texCoord`` 1
(KHR_texture_transform's texCoord too), Texture.uv_set, Mesh.uvs1.

Every scene here gives its two sets different coordinates (set 0 the mirror image of set 1
across u = 1/2), so a texture read with the wrong set lands mirrored: each test fails where
fsgl reads set 0 for every texture, as it did before.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fsgl.emitters import EmitterTables
from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.materials import Pbr, Texture
from fsgl.mesh import Mesh, texture_uvs
from fsgl.model import model_objects
from fsgl.scene import Scene, SceneObject, load_scene
from fsgl.scene_writer import save_scene
from gltf_files import QUAD_FACES, QUAD_POSITIONS, QUAD_UVS, quad_gltf, quads_gltf
from test_alpha import CAMERA as CARD_CAMERA, LAMP, NIGHT, QUADRANTS, assert_lit_through_the_holes, ground
from test_gltf_render import (BLACK, CAMERA, CHECKER_CELLS, WHITE, blocks, gbuffer_target, inside, pbr, pixel_uvs,
                              save, srgb_decode)
from fsgl.renderer import Renderer

MIRRORED_UVS = np.column_stack([1.0 - QUAD_UVS[:, 0], QUAD_UVS[:, 1]]).astype(np.float32)  # u -> 1 - u


def two_set_quad(tmp_path, material: dict, images: list[np.ndarray], name: str = "quad.glb"):
    """The quad of gltf_files with set 0 MIRRORED_UVS and set 1 QUAD_UVS (the uv the tests
    of test_gltf_render work out a pixel's texel from)."""
    return quad_gltf(tmp_path / name, material, images, uvs=MIRRORED_UVS, uvs1=QUAD_UVS)


# -- reading -------------------------------------------------------------------------------------

def test_texcoord_1_and_each_textures_set_are_read(tmp_path, recwarn):
    image = blocks(CHECKER_CELLS)
    material = pbr(baseColorTexture={"index": 0, "texCoord": 1}, emissiveTexture={"index": 0},
                   emissiveFactor=[1, 1, 1],
                   normalTexture={"index": 0, "texCoord": 0,
                                  "extensions": {"KHR_texture_transform": {"texCoord": 1, "scale": [2, 2]}}})
    for name in ("quad.glb", "quad.gltf"):
        (obj,) = model_objects(two_set_quad(tmp_path, material, [image], name))
        np.testing.assert_array_equal(obj.mesh.uvs1, QUAD_UVS)
        np.testing.assert_array_equal(obj.mesh.uvs, MIRRORED_UVS)
        m = obj.material
        # the transform's texCoord overrides the texture's own (KHR_texture_transform)
        assert (m.base_color_texture.uv_set, m.emissive_texture.uv_set, m.normal_texture.uv_set) == (1, 0, 1)
        assert m.base_color_texture.transform == m.emissive_texture.transform  # the same image, two sets
    assert not [w for w in recwarn if "coordinate" in str(w.message)]


def test_a_set_the_mesh_lacks_drops_its_texture_and_set_2_is_read_as_0(tmp_path):
    material = pbr(baseColorTexture={"index": 0, "texCoord": 1})
    with pytest.warns(UserWarning, match="no texture coordinate set 1; base_color_texture dropped"):
        (obj,) = model_objects(quad_gltf(tmp_path / "q.glb", material, [blocks(CHECKER_CELLS)]))
    assert obj.material.base_color_texture is None
    with pytest.warns(UserWarning, match="set 2; fsgl reads sets 0 and 1, set 0 is used"):
        (obj,) = model_objects(quad_gltf(tmp_path / "r.glb", pbr(baseColorTexture={"index": 0, "texCoord": 2}),
                                         [blocks(CHECKER_CELLS)]))
    assert obj.material.base_color_texture.uv_set == 0


def test_a_normal_map_of_set_1_gets_the_tangents_of_set_1():
    """Tangents point along +u of the set the normal map reads (set 1 here: +x; set 0's +u
    is -x)."""
    mesh = Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=MIRRORED_UVS, uvs1=QUAD_UVS)
    np.testing.assert_allclose(mesh.tangents[:, :3], [[-1, 0, 0]] * 4, atol=1e-6)
    flat = Texture(np.full((2, 2, 3), (128, 128, 255), np.uint8))
    for uv_set, along in ((0, -1.0), (1, 1.0)):
        obj = SceneObject(mesh, material=Pbr(normal_texture=Texture(flat.pixels, uv_set=uv_set)))
        np.testing.assert_allclose(obj.mesh.tangents[:, 0], along, atol=1e-6)


def test_a_bad_uv_set_is_a_one_line_error(tmp_path):
    with pytest.raises(FsglError, match="uv_set must be 0 or 1"):
        Texture(np.zeros((1, 1, 3), np.uint8), uv_set=2)
    quad_gltf(tmp_path / "m.glb", None)
    scene = tmp_path / "s.toml"
    scene.write_text('[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "m.glb"\nmaterial = "pbr"\n'
                     'base_color_texture = {path = "t.png", uv_set = 3}\n')
    with pytest.raises(FsglError, match="base_color_texture: uv_set must be 0 or 1"):
        load_scene(scene)


# -- the G-buffer: each slot reads its own set --------------------------------------------------

def checked_target(values: np.ndarray, renderer: Renderer, cells: np.ndarray, factor: float = 1.0) -> None:
    """``values`` (H, W, 3) hold factor x each cell's sRGB-decoded colour wherever filtering
    sees that cell alone, in the cell that QUAD_UVS (set 1) puts there; every cell seen."""
    uv, covered = pixel_uvs(renderer)
    row, col, clear = inside(uv, cells.shape[:2])
    clear &= covered
    error = np.abs(values.astype(np.float64) - factor * srgb_decode(cells)[row, col]).max(axis=-1)
    assert clear.sum() > 500 and error[clear].max() < 1e-2, f"off by {error[clear].max():.4f}"
    seen = np.zeros(cells.shape[:2], bool)
    seen[row[clear], col[clear]] = True
    assert seen.all()


def test_base_colour_on_set_1_and_emission_on_set_0_each_land_where_their_set_says(tmp_path, gl_ctx):
    """One material, two sets: the base colour reads set 1 (QUAD_UVS), the emission set 0
    (the mirror image), so the emission image is stored mirrored to land the same way."""
    mirrored = np.ascontiguousarray(blocks(CHECKER_CELLS)[:, ::-1])
    material = pbr(baseColorTexture={"index": 0, "texCoord": 1}, emissiveTexture={"index": 1},
                   emissiveFactor=[1.0, 1.0, 1.0])
    objects = model_objects(two_set_quad(tmp_path, material, [blocks(CHECKER_CELLS), mirrored]))
    renderer = Renderer(Scene(CAMERA, WHITE, objects), gl_ctx)
    try:
        albedo = renderer.aovs(["albedo"])["albedo"]
        save("uv_set1_albedo", albedo)
        checked_target(albedo, renderer, CHECKER_CELLS)
        checked_target(gbuffer_target(renderer, "emission")[..., :3], renderer, CHECKER_CELLS)
    finally:
        renderer.release()


# -- shadows and emitters test coverage in the coverage texture's set ---------------------------

def card_of_two_sets(material: Pbr) -> SceneObject:
    """test_alpha's card, its set 1 test_alpha's uvs and its set 0 their mirror image."""
    vertices = np.array([[-0.5, 1.0, -0.5], [0.5, 1.0, -0.5], [0.5, 1.0, 0.5], [-0.5, 1.0, 0.5]])
    uvs1 = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)
    uvs = np.column_stack([1.0 - uvs1[:, 0], uvs1[:, 1]])
    mesh = Mesh.create(vertices, np.array([[0, 2, 1], [0, 3, 2]]), source="card", uvs=uvs, uvs1=uvs1)
    return SceneObject(mesh, name="card", material=material)


@pytest.mark.parametrize("visibility", ["exact", "voxel", "cube"])
def test_a_masks_shadow_has_the_holes_of_its_own_set(gl_ctx, visibility):
    """The mask reads set 1: the lamp lights the ground through the quadrants set 1 cuts
    out (set 0 would cut out the other two)."""
    masked = Pbr(base_color=(0.8, 0.8, 0.8), base_color_texture=Texture(QUADRANTS, uv_set=1), alpha_mode="mask")
    renderer = Renderer(Scene(CARD_CAMERA, NIGHT, (ground(), card_of_two_sets(masked)), (LAMP,)), gl_ctx)
    try:
        image = renderer.render("fs-product", 16, aa=1, pixel_filter="center", visibility=visibility)
        aovs = renderer.aovs(["position", "object"])
    finally:
        renderer.release()
    assert_lit_through_the_holes(image, aovs)


def test_an_emitters_coverage_reads_its_own_set():
    """The emitter tables: emission coordinates in the emission texture's set, coverage
    coordinates in the base colour texture's."""
    emission = Texture(np.full((2, 2, 3), 255, np.uint8), uv_set=0)
    material = Pbr(emissive=(1.0, 1.0, 1.0), emissive_texture=emission,
                   base_color_texture=Texture(QUADRANTS, uv_set=1), alpha_mode="mask")
    obj = card_of_two_sets(material)
    geometry = SceneGeometry.from_scene(Scene(CARD_CAMERA, NIGHT, (obj,)))
    tables = EmitterTables.of(geometry, 4096)
    faces = geometry.mesh.faces
    np.testing.assert_array_equal(tables.triangles[:, 3].reshape(-1, 2, 2), obj.mesh.uvs[faces][:, :2])
    np.testing.assert_array_equal(tables.triangles[:, 6].reshape(-1, 2, 2), obj.mesh.uvs1[faces][:, :2])
    np.testing.assert_array_equal(tables.triangles[:, 7, :2], obj.mesh.uvs1[faces][:, 2])


# -- written and read again ------------------------------------------------------------------------

def test_save_scene_keeps_both_sets_and_each_textures_set(tmp_path):
    """Two parts (so each is written as a PLY of its own, set 1 as s1, t1) and their textures'
    sets in the scene file."""
    material = pbr(baseColorTexture={"index": 0, "texCoord": 1}, emissiveTexture={"index": 0},
                   emissiveFactor=[1, 1, 1])
    path = quads_gltf(tmp_path / "two.glb", [material, material], [blocks(CHECKER_CELLS)],
                      uvs=MIRRORED_UVS, uvs1=QUAD_UVS)
    scene = Scene(CAMERA, BLACK, model_objects(path))
    (tmp_path / "saved").mkdir()
    save_scene(scene, tmp_path / "saved" / "s.toml")
    again = load_scene(tmp_path / "saved" / "s.toml")
    for before, after in zip(scene.objects, again.objects):
        np.testing.assert_array_equal(after.mesh.uvs1, before.mesh.uvs1)
        np.testing.assert_array_equal(after.mesh.uvs, before.mesh.uvs)
        assert after.material.base_color_texture.uv_set == 1 and after.material.emissive_texture.uv_set == 0


def test_the_mitsuba_export_gives_an_object_the_set_its_textures_read(tmp_path):
    """A Mitsuba mesh has one set: set 1 where every texture reads it, set 0 (with a warning)
    where they read both."""
    import trimesh
    from fsgl.export.mitsuba import export_mitsuba
    image = blocks(CHECKER_CELLS)
    for material, expected in ((pbr(baseColorTexture={"index": 0, "texCoord": 1}), QUAD_UVS),
                               (pbr(baseColorTexture={"index": 0, "texCoord": 1}, emissiveTexture={"index": 0},
                                    emissiveFactor=[1, 1, 1]), MIRRORED_UVS)):
        objects = model_objects(two_set_quad(tmp_path, material, [image]))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            export_mitsuba(Scene(CAMERA, WHITE, objects), tmp_path / "s.xml", spp=4)
        assert any("two texture coordinate sets" in str(w.message) for w in caught) == (expected is MIRRORED_UVS)
        (ply,) = (tmp_path / "s_files").glob("object*.ply")
        exported = trimesh.load(ply, process=False)
        # u, v as fsgl's (Mitsuba's convention), which trimesh's PLY reader keeps as they are
        np.testing.assert_allclose(np.asarray(exported.visual.uv), expected, atol=1e-7)


def test_texture_uvs_picks_the_set(tmp_path):
    mesh = Mesh.create(QUAD_POSITIONS, QUAD_FACES, uvs=MIRRORED_UVS, uvs1=QUAD_UVS)
    image = np.zeros((1, 1, 3), np.uint8)
    np.testing.assert_array_equal(texture_uvs(mesh, Texture(image, uv_set=1)), QUAD_UVS)
    np.testing.assert_array_equal(texture_uvs(mesh, Texture(image)), MIRRORED_UVS)
    np.testing.assert_array_equal(texture_uvs(mesh, None), MIRRORED_UVS)


def test_a_primitive_without_a_material_keeps_its_texture_coordinates(tmp_path):
    """trimesh drops a glTF primitive's TEXCOORD_0 where it has no material; a scene file
    that gives the mesh a textured one needs them (before: the texture was dropped)."""
    quad_gltf(tmp_path / "plain.glb", None, uvs=MIRRORED_UVS, uvs1=QUAD_UVS)
    (obj,) = model_objects(tmp_path / "plain.glb")
    np.testing.assert_array_equal(obj.mesh.uvs, MIRRORED_UVS)
    np.testing.assert_array_equal(obj.mesh.uvs1, QUAD_UVS)
    from PIL import Image
    Image.fromarray(blocks(CHECKER_CELLS)).save(tmp_path / "checker.png")
    (tmp_path / "s.toml").write_text('[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "plain.glb"\n'
                                     'material = "pbr"\nbase_color_texture = {path = "checker.png", uv_set = 1}\n')
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "texture dropped"
        texture = load_scene(tmp_path / "s.toml").objects[0].material.base_color_texture
    assert texture.uv_set == 1
