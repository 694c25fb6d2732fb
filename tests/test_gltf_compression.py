"""glTF files as exporters compress them: KHR_draco_mesh_compression meshes (decoded by
trimesh with DracoPy, a dependency of fsgl) and EXT_texture_webp images (Pillow), which
fsgl reads; without the decoder a file that requires one is a one-line error naming it."""

from __future__ import annotations

import importlib.util
import json
import struct

import numpy as np
import pytest
import trimesh
from PIL import Image
from trimesh.visual.material import PBRMaterial

from fsgl.errors import FsglError
from fsgl.model import model_objects

# A smooth image, so that WebP's lossy coding stays close to it.
RAMP = np.stack([*np.meshgrid(np.linspace(30, 220, 32), np.linspace(60, 200, 32)), np.full((32, 32), 128.0)],
                axis=-1).astype(np.uint8)


def textured_sphere() -> trimesh.Trimesh:
    sphere = trimesh.creation.icosphere(subdivisions=3)
    uv = sphere.vertices[:, :2] * 0.5 + 0.5  # trimesh's convention (v up): fsgl's is 1 - v
    material = PBRMaterial(baseColorTexture=Image.fromarray(RAMP), metallicFactor=0.0, roughnessFactor=0.5)
    sphere.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    return sphere


def exported(tmp_path, **options) -> tuple:
    """The sphere as trimesh exports it with ``options`` (extension_draco, extension_webp),
    the file's required extensions, and what fsgl reads of it."""
    data = trimesh.exchange.gltf.export_glb(trimesh.Scene(textured_sphere()), **options)
    path = tmp_path / "sphere.glb"
    path.write_bytes(data)
    length = struct.unpack("<I", data[12:16])[0]
    required = json.loads(data[20:20 + length]).get("extensionsRequired", [])
    (obj,) = model_objects(path)
    return required, obj


def test_a_draco_compressed_mesh_is_read(tmp_path):
    """The same triangles, within Draco's quantisation (14 bits of the box, what trimesh
    and Blender write), and the same texture coordinates to their quantisation."""
    required, obj = exported(tmp_path, extension_draco=True)
    assert required == ["KHR_draco_mesh_compression"]
    sphere = textured_sphere()
    mesh = obj.mesh
    assert len(mesh.faces) == len(sphere.faces)
    # Draco may reorder vertices: match each decoded vertex to its nearest original.
    distance = np.linalg.norm(mesh.vertices[:, None] - sphere.vertices[None], axis=-1)
    nearest = distance.argmin(axis=1)
    assert distance.min(axis=1).max() < 2.0 * 2.0 ** -14  # the box is 2 wide
    expected_uv = np.column_stack([sphere.visual.uv[:, 0], 1.0 - sphere.visual.uv[:, 1]])[nearest]
    np.testing.assert_allclose(mesh.uvs, expected_uv, atol=2e-3)
    np.testing.assert_array_equal(obj.material.base_color_texture.pixels, RAMP)
    # the faces are the original's, vertex for vertex
    assert {tuple(sorted(f)) for f in nearest[mesh.faces]} == {tuple(sorted(f)) for f in sphere.faces}


def test_a_webp_texture_is_read(tmp_path):
    required, obj = exported(tmp_path, extension_webp=True)
    assert required == ["EXT_texture_webp"]
    pixels = obj.material.base_color_texture.pixels
    assert pixels.shape[:2] == RAMP.shape[:2]
    assert np.abs(pixels[..., :3].astype(float) - RAMP).mean() < 3.0  # lossy, on a smooth ramp


def test_without_dracopy_a_draco_file_is_a_one_line_error(tmp_path, monkeypatch):
    data = trimesh.exchange.gltf.export_glb(trimesh.Scene(textured_sphere()), extension_draco=True)
    (tmp_path / "d.glb").write_bytes(data)
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "DracoPy" else find_spec(name, *a))
    with pytest.raises(FsglError, match="requires KHR_draco_mesh_compression.*KHR_draco_mesh_compression needs DracoPy"):
        model_objects(tmp_path / "d.glb")
