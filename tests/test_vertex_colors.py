"""Vertex colours: glTF's COLOR_0 (linear) and a PLY's, OBJ's or OFF's (sRGB bytes) multiply
the material's colour in the G-buffer, so every sampler, the viewer and batch see them."""

from __future__ import annotations

import numpy as np
import pytest

from fsgl.image_io import srgb_decode
from fsgl.materials import Pbr
from fsgl.mesh import Mesh
from fsgl.model import load_scene, model_objects
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject
from fsgl.scene_writer import save_scene

RED, BLUE = (200, 30, 30, 255), (20, 40, 220, 255)


def assert_rows(actual: np.ndarray, row: np.ndarray, rtol: float = 1e-6) -> None:
    """Every row of ``actual`` is ``row``."""
    np.testing.assert_allclose(actual, np.broadcast_to(row, actual.shape), rtol=rtol)


def two_colour_box(path, material: bool = False):
    """A unit box whose top four vertices are RED and the others BLUE (glTF: as COLOR_0)."""
    import trimesh

    box = trimesh.creation.box()
    colours = np.where(box.vertices[:, 1:2] > 0, RED, BLUE).astype(np.uint8)
    if material:
        box.visual = trimesh.visual.TextureVisuals(
            uv=np.zeros((len(box.vertices), 2)), material=trimesh.visual.material.PBRMaterial(
                baseColorFactor=[0.5, 0.5, 0.5, 1.0], metallicFactor=0.0, roughnessFactor=1.0))
        box.visual.vertex_attributes["color"] = colours
    else:
        box.visual.vertex_colors = colours
    box.export(path)
    return path


def test_a_ply_s_colours_are_its_albedo_srgb_decoded(tmp_path):
    (obj,) = model_objects(two_colour_box(tmp_path / "box.ply"))
    assert obj.material is None and obj.albedo == (1.0, 1.0, 1.0)
    top = obj.mesh.vertices[:, 1] > 0
    assert_rows(obj.mesh.colors[top][:, :3], srgb_decode(np.array(RED[:3]) / 255))
    assert_rows(obj.mesh.colors[~top][:, :3], srgb_decode(np.array(BLUE[:3]) / 255))


def test_gltf_color_0_is_linear_and_multiplies_the_base_colour(tmp_path):
    (plain,) = model_objects(two_colour_box(tmp_path / "box.glb"))
    top = plain.mesh.vertices[:, 1] > 0
    assert_rows(plain.mesh.colors[top][:, :3], np.array(RED[:3]) / 255)
    (with_material,) = model_objects(two_colour_box(tmp_path / "pbr.glb", material=True))
    assert isinstance(with_material.material, Pbr) and with_material.albedo != (1.0, 1.0, 1.0)
    top = with_material.mesh.vertices[:, 1] > 0  # beside a material, trimesh keeps COLOR_0 apart
    assert_rows(with_material.mesh.colors[top][:, :3], np.array(RED[:3]) / 255)
    assert_rows(with_material.mesh.colors[~top][:, :3], np.array(BLUE[:3]) / 255)


def test_the_albedo_aov_and_the_furnace_are_the_vertex_colour(gl_ctx, tmp_path):
    """Seen from above, the box's top face is RED at every pixel (its four vertices are): the
    albedo AOV holds it. A flat quad coloured so in the white furnace: radiance = colour x L."""
    scene = load_scene(two_colour_box(tmp_path / "box.ply"), ground=False, width=32, height=32)
    camera = Camera(eye=(0.0, 3.0, 0.001), target=(0.0, 0.0, 0.0), fov_y=15.0, width=32, height=32)
    furnace = Environment(constant=(1.0, 1.0, 1.0))
    renderer = Renderer(Scene(camera, furnace, scene.objects), gl_ctx)
    aovs = renderer.aovs(["albedo", "object"])
    renderer.release()
    red = srgb_decode(np.array(RED[:3]) / 255)
    covered = aovs["object"] == 0
    assert covered.all()
    assert_rows(aovs["albedo"][covered], red, 1e-5)
    quad = Mesh.create(np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], float), [[0, 2, 1], [0, 3, 2]],
                       colors=np.tile([*red, 1.0], (4, 1)))
    renderer = Renderer(Scene(camera, furnace, (SceneObject(quad, albedo=(1.0, 1.0, 1.0)),)), gl_ctx)
    image = renderer.render("brdf", 4, aa=1)
    renderer.release()
    assert_rows(image.reshape(-1, 3), red, 1e-5)


def test_scene_files_take_or_drop_the_colours_and_save_scene_keeps_them(tmp_path):
    path = two_colour_box(tmp_path / "box.ply")
    table = {"environment": {"constant": [1, 1, 1]}, "object": [{"mesh": str(path)}]}
    (obj,) = load_scene(table).objects
    assert obj.mesh.colors is not None and obj.albedo == (1.0, 1.0, 1.0)
    (dropped,) = load_scene({**table, "object": [{"mesh": str(path), "vertex_colors": False}]}).objects
    assert dropped.mesh.colors is None and dropped.albedo == (0.8, 0.8, 0.8)
    # A mesh written out (a glTF part, here one made in memory) keeps its colours, to 8 bits.
    mesh = Mesh.create(obj.mesh.vertices, obj.mesh.faces, colors=obj.mesh.colors,
                       uvs=np.zeros((len(obj.mesh.vertices), 2)))
    save_scene(Scene(Camera(), Environment(constant=(1, 1, 1)), (SceneObject(mesh, albedo=(1, 1, 1)),)),
               tmp_path / "saved.toml")
    (back,) = load_scene(tmp_path / "saved.toml").objects
    np.testing.assert_allclose(back.mesh.colors, obj.mesh.colors, atol=1e-6)
    assert back.mesh.uvs is not None


def test_unusable_colours_are_dropped_with_a_warning():
    with pytest.warns(UserWarning, match="vertex colours hold NaN"):
        mesh = Mesh.create(np.eye(3), [[0, 1, 2]], colors=np.full((3, 4), np.nan))
    assert mesh.colors is None
