"""Mitsuba export of materials (fsgl/export/mitsuba.py): the XML of each kind, that Mitsuba
loads and renders it, the conductor's loaded BSDF against fsgl's numpy twin, and the
texture-coordinate and normal-map conventions (the module docstring's (d), (e))."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import trimesh

mi = pytest.importorskip("mitsuba")

from fsgl.export.mitsuba import export_mitsuba, mitsuba_scene_dict  # noqa: E402
from fsgl.materials import Conductor, Diffuse, Pbr, Texture, Unlit  # noqa: E402
from fsgl.materials.bsdf import Bsdf  # noqa: E402
from fsgl.mesh import Mesh  # noqa: E402
from fsgl.scene import Camera, Environment, Scene, SceneObject  # noqa: E402

from mitsuba_reference import VARIANT, render_loaded  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant(VARIANT)


@dataclass(frozen=True)
class UvMesh(Mesh):
    """A Mesh with texture coordinates (glTF convention), until fsgl.mesh.Mesh has them."""

    uvs: np.ndarray | None = None

    def transformed(self, matrix: np.ndarray) -> "UvMesh":
        m = super().transformed(matrix)
        return UvMesh(m.vertices, m.normals, m.faces, self.uvs)


def sphere() -> Mesh:
    s = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    return Mesh.create(s.vertices, s.faces)


def quad() -> UvMesh:
    """A unit quad facing +z; glTF UVs: (0, 0) at its top-left (x −, y +)."""
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    m = Mesh.create(v, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0, 0, 1.0], (4, 1)))
    return UvMesh(m.vertices, m.normals, m.faces, np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32))


def scene_of(mesh: Mesh, material) -> Scene:
    camera = Camera(eye=(0, 0, 3), target=(0, 0, 0), up=(0, 1, 0), width=16, height=12)
    return Scene(camera, Environment(constant=(1, 1, 1)), (SceneObject(mesh, name="thing", material=material),))


def textures() -> dict[str, Texture]:
    rng = np.random.default_rng(0)
    normal = np.zeros((8, 8, 3), np.uint8)
    normal[...] = (128, 200, 220)  # tilted towards the map's +Y (image up)
    return {"base_color_texture": Texture(rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)),
            "metallic_roughness_texture": Texture(rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)),
            "normal_texture": Texture(normal),
            "emissive_texture": Texture(rng.integers(0, 256, (8, 8, 3), dtype=np.uint8))}


MATERIALS = {
    "diffuse": Diffuse((0.7, 0.5, 0.3)),
    "diffuse_textured": Diffuse((1, 1, 1), albedo_texture=Texture(np.full((4, 4, 3), 128, np.uint8))),
    "conductor": Conductor(0.2, (0.9, 0.6, 0.3)),
    "pbr": Pbr((0.8, 0.6, 0.4), 0.3, 0.5, emissive=(0.5, 0.2, 0.1)),
    "pbr_textured": Pbr((0.8, 0.6, 0.4), 0.7, 0.6, emissive=(2.0, 1.0, 1.0), **textures()),
    "unlit_textured": Unlit((0.9, 0.8, 0.7), Texture(np.full((4, 4, 3), 200, np.uint8))),
}


def test_conductor_xml(tmp_path: Path) -> None:
    export_mitsuba(scene_of(sphere(), Conductor(0.2, (0.9, 0.6, 0.3))), tmp_path / "s.xml", spp=4)
    shape = ET.parse(tmp_path / "s.xml").getroot().find("shape")
    outer = shape.find("bsdf")
    assert outer.get("type") == "twosided"
    inner = outer.find("bsdf")
    assert inner.get("type") == "roughconductor"
    values = {e.get("name"): e.get("value") for e in inner}
    assert values == {"distribution": "ggx", "alpha": "0.2", "material": "none",
                      "specular_reflectance": "0.9, 0.6, 0.3", "sample_visible": "true"}


@pytest.mark.parametrize("kind", list(MATERIALS))
def test_each_kind_loads_and_renders(tmp_path: Path, kind: str) -> None:
    out = tmp_path / "s.xml"
    scene = scene_of(quad(), MATERIALS[kind])
    export_mitsuba(scene, out, spp=4)
    image = render_loaded(mi.load_file(str(out)), seed=0)
    assert image.shape == (12, 16, 3) and np.isfinite(image).all() and image.max() > 0.05
    from_dict = render_loaded(mi.load_dict(mitsuba_scene_dict(scene, spp=4)), seed=0)
    assert np.isfinite(from_dict).all()
    files = sorted(p.name for p in (tmp_path / "s_files").iterdir())
    if kind == "pbr_textured":
        assert files == ["environment.exr", "object00_thing.ply", "object00_thing_base_color.png",
                         "object00_thing_emission.exr", "object00_thing_metallic.png",
                         "object00_thing_normal.png", "object00_thing_roughness.png"]


def test_conductor_loaded_eval_equals_numpy(tmp_path: Path) -> None:
    material = Conductor(0.15, (0.9, 0.6, 0.3))
    export_mitsuba(scene_of(sphere(), material), tmp_path / "s.xml", spp=4)
    scene = mi.load_file(str(tmp_path / "s.xml"))
    ray = mi.Ray3f(mi.Point3f(0.1, 0.2, 3.0), mi.Vector3f(0, 0, -1))
    si = scene.ray_intersect(ray)
    assert si.is_valid()
    n = np.array(si.sh_frame.n)
    wo = -np.array(ray.d)
    fsgl_bsdf = Bsdf.at(material.gpu(), n, wo)
    rng = np.random.default_rng(1)
    mirror = 2 * (wo @ n) * n - wo
    for k in range(20):
        wi = mirror + rng.normal(scale=0.2, size=3)
        wi /= np.linalg.norm(wi)
        if wi @ n < 0.05:
            continue
        ours = fsgl_bsdf.eval(wi[None])[0]
        theirs = np.array(si.bsdf().eval(mi.BSDFContext(), si, si.to_local(mi.Vector3f(*wi))))
        np.testing.assert_allclose(ours, theirs, rtol=2e-4, atol=1e-6)


def hit(scene: "mi.Scene", x: float, y: float):
    return scene.ray_intersect(mi.Ray3f(mi.Point3f(x, y, 3.0), mi.Vector3f(0, 0, -1)))


def test_uvs_need_no_flip(tmp_path: Path) -> None:
    """The image's top row lands where glTF v = 0 is (the quad's top), sRGB decoded."""
    pixels = np.zeros((4, 4, 3), np.uint8)
    pixels[:2] = 128  # top half grey, bottom black
    export_mitsuba(scene_of(quad(), Diffuse((1, 1, 1), albedo_texture=Texture(pixels))), tmp_path / "s.xml", spp=4)
    scene = mi.load_file(str(tmp_path / "s.xml"))
    top, bottom = hit(scene, 0.0, 0.5), hit(scene, 0.0, -0.5)
    np.testing.assert_allclose(np.array(top.uv), [0.5, 0.25], atol=1e-6)
    ctx, wi = mi.BSDFContext(), mi.Vector3f(0, 0, 1)
    f_top = np.array(top.bsdf().eval(ctx, top, wi)) * np.pi
    f_bottom = np.array(bottom.bsdf().eval(ctx, bottom, wi)) * np.pi
    np.testing.assert_allclose(f_top, ((128 / 255 + 0.055) / 1.055) ** 2.4, rtol=1e-4)
    np.testing.assert_allclose(f_bottom, 0.0, atol=1e-7)


def test_normal_map_bends_towards_image_up(tmp_path: Path) -> None:
    """glTF's +Y (green) is the image's up, the quad's +y: Mitsuba's frame t agrees (e)."""
    material = Pbr((1, 1, 1), 0.0, 1.0, normal_texture=textures()["normal_texture"])
    export_mitsuba(scene_of(quad(), material), tmp_path / "s.xml", spp=4)
    scene = mi.load_file(str(tmp_path / "s.xml"))  # kept alive: si refers to its shapes
    si = hit(scene, 0.0, 0.0)
    assert np.allclose(np.array(si.sh_frame.t), [0, 1, 0], atol=1e-6)
    ctx = mi.BSDFContext()
    up, down = (si.to_local(mi.Vector3f(0, s * 0.6, 0.8)) for s in (1, -1))
    assert float(np.array(si.bsdf().eval(ctx, si, up))[0]) > 1.2 * float(np.array(si.bsdf().eval(ctx, si, down))[0])
