"""trimesh and pyrender objects in: Scene.from_trimesh and Scene.from_pyrender keep their
materials (factors, textures, vertex colours), so they render as the same model read from
its file does."""

from __future__ import annotations

import numpy as np
import pytest

from fsgl.materials import Pbr
from fsgl.model import model_objects
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene
from gltf_files import CHECKER, quad_gltf

WHITE = Environment(constant=(1.0, 1.0, 1.0))
CAMERA = Camera(eye=(0.5, 0.5, 1.6), target=(0.5, 0.5, 0.0), fov_y=38.0, width=48, height=48)
MATERIAL = {"pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.8, 0.6, 1.0], "metallicFactor": 0.0,
                                     "roughnessFactor": 0.7, "baseColorTexture": {"index": 0}},
            "doubleSided": True}


def albedo_of(gl_ctx, objects) -> np.ndarray:
    renderer = Renderer(Scene(CAMERA, WHITE, tuple(objects)), gl_ctx)
    try:
        return renderer.aovs(["albedo"])["albedo"]
    finally:
        renderer.release()


@pytest.fixture
def quad_file(tmp_path):
    return quad_gltf(tmp_path / "quad.glb", MATERIAL, [np.repeat(np.repeat(CHECKER, 8, 0), 8, 1)])


def test_from_trimesh_keeps_a_gltf_s_material_and_texture(gl_ctx, quad_file):
    import trimesh

    scene = Scene.from_trimesh(trimesh.load(quad_file), WHITE, CAMERA)
    (obj,) = scene.objects
    assert isinstance(obj.material, Pbr) and obj.material.base_color_texture is not None
    assert obj.material.roughness == pytest.approx(0.7)
    expected = albedo_of(gl_ctx, model_objects(quad_file))
    assert expected.max() > 0.3
    np.testing.assert_allclose(albedo_of(gl_ctx, scene.objects), expected, atol=1e-2)  # trimesh's 8-bit factor


def test_from_pyrender_keeps_the_material_texture_upright_and_vertex_colours(gl_ctx, quad_file):
    """pyrender's texture coordinates are OpenGL's (v up), its images top row first."""
    import pyrender
    import trimesh

    geometry = next(iter(trimesh.load(quad_file).geometry.values()))
    scene = pyrender.Scene()
    scene.add(pyrender.Mesh.from_trimesh(geometry))
    (obj,) = Scene.from_pyrender(scene, WHITE).objects
    assert isinstance(obj.material, Pbr) and obj.material.base_color_texture is not None
    np.testing.assert_allclose(albedo_of(gl_ctx, [obj]), albedo_of(gl_ctx, model_objects(quad_file)), atol=1e-2)

    box = trimesh.creation.box()
    box.visual.vertex_colors = np.tile([200, 30, 30, 255], (len(box.vertices), 1)).astype(np.uint8)
    coloured = pyrender.Scene()
    coloured.add(pyrender.Mesh.from_trimesh(box))
    (cube,) = Scene.from_pyrender(coloured, WHITE).objects
    # pyrender keeps them as floats, glTF's COLOR_0: linear, taken as they are.
    assert cube.mesh.colors is not None
    np.testing.assert_allclose(cube.mesh.colors[0], np.array([200, 30, 30, 255]) / 255, rtol=1e-6)
