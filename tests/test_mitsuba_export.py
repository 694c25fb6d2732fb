"""Mitsuba 3 export: the XML round trip, the conventions shared with Mitsuba, error cases.

The conventions tested here are those written in fsgl/export/mitsuba.py's docstring:
(a) image orientation, (b) background pixels = fsgl's environment lookup through fsgl's
camera rays, (c) the direction of rotation_deg. Images are tiny (48×36) so the file runs
in a few seconds with mitsuba's scalar_rgb variant.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

mi = pytest.importorskip("mitsuba")

from fsgl.envmap import EnvironmentMap  # noqa: E402
from fsgl.errors import FsglError  # noqa: E402
from fsgl.export.mitsuba import export_mitsuba, mitsuba_scene_dict, mitsuba_scene_fingerprint  # noqa: E402
from fsgl.image_io import write_image  # noqa: E402
from fsgl.lights import Light  # noqa: E402
from fsgl.mesh import load_mesh  # noqa: E402
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE  # noqa: E402
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene, object_matrix  # noqa: E402

from mitsuba_reference import VARIANT, render_loaded, render_mitsuba  # noqa: E402

W, H = 48, 36


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant(VARIANT)


@pytest.fixture(scope="module")
def smooth_env(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A coarse map whose colour is 0.5 + 0.4·d (the texel's direction): smooth, so the
    pixel footprint hardly matters, yet every texel differs from its neighbours by ~0.04,
    so a half-texel or mirrored lookup would show."""
    h, w = 32, 64
    u = (np.arange(w) + 0.5) / w  # texel positions of fsgl.envmap / Mitsuba
    v = np.arange(h) / (h - 1)
    phi, theta = np.meshgrid(2 * np.pi * u, np.pi * v)
    d = np.stack([np.sin(phi) * np.sin(theta), np.cos(theta), -np.cos(phi) * np.sin(theta)], -1)
    path = tmp_path_factory.mktemp("env") / "smooth.exr"
    write_image(path, (0.5 + 0.4 * d).astype(np.float32))
    return path


def default_scene() -> Scene:
    return load_scene(DEFAULT_SCENE).with_overrides(width=W, height=H)


def block_means(image: np.ndarray, k: int = 6) -> np.ndarray:
    h, w, c = image.shape
    return image.reshape(h // k, k, w // k, k, c).mean(axis=(1, 3))


def block_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Mean absolute difference of 6×6-pixel block means, relative to the mean level."""
    ba, bb = block_means(a), block_means(b)
    return float(np.abs(ba - bb).mean() / bb.mean())


# -- round trip -----------------------------------------------------------------------------
def test_xml_round_trip_matches_dict_render(tmp_path: Path) -> None:
    scene = default_scene()
    out = tmp_path / "scene.xml"
    export_mitsuba(scene, out, spp=64)
    assert (tmp_path / "scene_files" / "environment.exr").is_file()
    assert len(list((tmp_path / "scene_files").glob("*.ply"))) == len(scene.objects)
    from_xml = render_loaded(mi.load_file(str(out)), seed=1)
    from_dict = render_mitsuba(scene, spp=64, seed=0)
    assert from_xml.shape == (H, W, 3) and np.isfinite(from_xml).all()
    # Independent 64-spp renders of the default scene differ by 1.1-1.5 % in this measure
    # (5 seeds); 3.5 % leaves room for noise, while a 10 % darker or brighter ground
    # (checked below) gives about 9 %.
    assert block_difference(from_xml, from_dict) < 0.035
    np.testing.assert_allclose(from_xml.mean(axis=(0, 1)), from_dict.mean(axis=(0, 1)), rtol=0.015)
    ground = replace(scene.objects[0], albedo=(0.66, 0.66, 0.66))
    brighter = replace(scene, objects=(ground,) + scene.objects[1:])
    assert block_difference(render_mitsuba(brighter, spp=64, seed=2), from_dict) > 0.06


@pytest.mark.filterwarnings("ignore:.*Mitsuba's spot falls off")
def test_xml_lights_are_the_dict_form_s(tmp_path: Path) -> None:
    """A point, a directional and a spot light under a black sky: the XML's emitters (a
    point, a vector, a look-at) render as the dict form's, and light the scene."""
    lights = (Light("point", 2.0, color=(1.0, 0.8, 0.6), position=(0.6, 1.4, 0.8)),
              Light("directional", 1.5, direction=(-1.0, -1.5, -0.6)),
              Light("spot", 5.0, position=(0.2, 2.0, 0.5), direction=(-0.1, -1.0, -0.2), outer_cone_deg=30.0))
    scene = replace(default_scene(), environment=Environment(constant=(0.0, 0.0, 0.0)), lights=lights)
    export_mitsuba(scene, tmp_path / "lamps.xml", spp=64)
    assert not (tmp_path / "lamps_files" / "environment.exr").exists()  # a black sky is left out
    from_xml = render_loaded(mi.load_file(str(tmp_path / "lamps.xml")), seed=0)
    from_dict = render_mitsuba(scene, spp=64, seed=0)
    assert from_xml.mean() > 0.02
    np.testing.assert_allclose(from_xml, from_dict, atol=1e-5)
    unlit = render_mitsuba(replace(scene, lights=lights[:2]), spp=64, seed=0)
    assert from_dict.mean() > 1.05 * unlit.mean()  # the spot is there


def test_xml_mesh_is_world_space_with_normals(tmp_path: Path) -> None:
    scene = default_scene()
    export_mitsuba(scene, tmp_path / "scene.xml", spp=4)
    sphere_index = next(i for i, o in enumerate(scene.objects) if o.name == "sphere")
    written = load_mesh(tmp_path / "scene_files" / f"object{sphere_index:02d}_sphere.ply")
    expected = scene.objects[sphere_index].world_mesh()
    np.testing.assert_allclose(written.vertices, expected.vertices, atol=1e-6)
    np.testing.assert_allclose(written.normals, expected.normals, atol=1e-6)


def test_constant_environment_and_scale(tmp_path: Path) -> None:
    env = Environment(constant=(2.0, 1.0, 0.5), scale=1.5)
    out = tmp_path / "const.xml"
    export_mitsuba(Scene(Camera(width=8, height=6), env), out, spp=1)
    image = render_loaded(mi.load_file(str(out)))
    np.testing.assert_allclose(image, np.broadcast_to([3.0, 1.5, 0.75], image.shape), rtol=1e-5)


# -- conventions ----------------------------------------------------------------------------
def test_orientation_row0_top_and_no_mirroring() -> None:
    """(a) A black sphere right of and above the target, on a white background, appears
    where fsgl's view and projection matrices put its centre."""
    camera = Camera(width=W, height=H)
    right, up, _ = camera.basis()
    centre = np.asarray(camera.target) + 0.6 * right + 0.4 * up
    sphere = load_mesh(ASSETS_DIR / "meshes" / "sphere.ply")
    obj = SceneObject(sphere, object_matrix(centre, (0, 0, 0), 0.2), albedo=(0.0, 0.0, 0.0))
    image = render_mitsuba(Scene(camera, Environment(constant=(1, 1, 1)), (obj,)), spp=16)
    coverage = np.clip(1.0 - image.mean(axis=-1), 0.0, 1.0)  # 1 on the sphere, 0 outside
    rows, cols = np.mgrid[0:H, 0:W] + 0.5
    col = float((coverage * cols).sum() / coverage.sum())
    row = float((coverage * rows).sum() / coverage.sum())
    clip = camera.projection_matrix(0.1, 100.0) @ camera.view_matrix() @ np.append(centre, 1.0)
    ndc = clip[:3] / clip[3]
    expected_col, expected_row = (ndc[0] + 1) / 2 * W, (1 - ndc[1]) / 2 * H
    assert col > W / 2 and row < H / 2  # right half, upper half
    # The sphere's image is ~6 px wide; perspective moves its centroid off the projected
    # centre by well under 0.1 px, and a mirrored or flipped image by over 10 px.
    assert abs(col - expected_col) < 0.3 and abs(row - expected_row) < 0.3


# A wrong rotation for each case: half a turn (a map read with u off by ½, e.g. from
# atan2(x, z)) for 0°, the opposite sense of rotation for 90°.
@pytest.mark.parametrize("rotation_deg, wrong_deg", [(0.0, 180.0), (90.0, -90.0)])
def test_background_equals_fsgl_lookup(smooth_env: Path, rotation_deg: float,
                                       wrong_deg: float) -> None:
    """(b) and (c): with no objects Mitsuba shows fsgl's lookup through fsgl's rays."""
    camera = Camera(fov_y=60.0, width=W, height=H)  # wide: covers much of the map
    env = Environment(path=smooth_env, rotation_deg=rotation_deg)
    envmap = EnvironmentMap.load(env)
    image = render_mitsuba(Scene(camera, env), spp=16)
    # Mitsuba averages 16 jittered samples over each 1.25° pixel. The map changes by at
    # most 0.4 per radian, so one sample strays up to ±0.0044 from the centre value
    # (std 0.0025 for two axes); the mean of 16 has std ~0.0006, and the 1728×3 values
    # stay within 0.0033 (measured). 0.006 is about twice that, while a lookup half a
    # texel off differs by ~0.02 and a wrong rotation by more than 0.2.
    assert np.abs(image - envmap.lookup(camera.ray_directions())).max() < 0.006
    shifted = _lookup_shifted(envmap, camera, du=0.5 / envmap.width)
    assert np.abs(image - shifted).max() > 0.015
    wrong = EnvironmentMap.load(replace(env, rotation_deg=wrong_deg))
    assert np.abs(image - wrong.lookup(camera.ray_directions())).max() > 0.2


def _lookup_shifted(envmap: EnvironmentMap, camera: Camera, du: float) -> np.ndarray:
    d = envmap.to_local(camera.ray_directions())
    u = np.mod(np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi) + du, 1.0)
    v = np.arccos(np.clip(d[..., 1], -1, 1)) / math.pi
    return envmap.lookup_uv(u, v)


def test_positive_rotation_moves_minus_z_to_minus_x(smooth_env: Path) -> None:
    """(c) stated without fsgl's rotation code: after rotation_deg = +90 a camera looking
    along −X sees what the unrotated map holds towards −Z (0.5 + 0.4·(0, 0, −1))."""
    camera = Camera(eye=(0, 0, 0), target=(-1, 0, 0), fov_y=1.0, width=1, height=1)
    image = render_mitsuba(Scene(camera, Environment(path=smooth_env, rotation_deg=90.0)), spp=4)
    unrotated = EnvironmentMap.load(Environment(path=smooth_env))
    np.testing.assert_allclose(image[0, 0], unrotated.lookup(np.array([0.0, 0.0, -1.0])), atol=0.01)
    assert abs(float(image[0, 0, 2]) - 0.1) < 0.02  # blue = 0.5 + 0.4·z with z = −1


# -- errors ---------------------------------------------------------------------------------
def test_missing_output_folder_is_one_line_error(tmp_path: Path) -> None:
    with pytest.raises(FsglError, match="does not exist") as info:
        export_mitsuba(default_scene(), tmp_path / "missing" / "scene.xml")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("name, spp, message", [
    ("scene.exr", 16, "ends in .xml"),
    ("scene.xml", 0, "positive integer"),
])
def test_bad_arguments(tmp_path: Path, name: str, spp: int, message: str) -> None:
    with pytest.raises(FsglError, match=message):
        export_mitsuba(default_scene(), tmp_path / name, spp=spp)
    assert not (tmp_path / name).exists()


def test_output_is_a_folder(tmp_path: Path) -> None:
    (tmp_path / "scene.xml").mkdir()
    with pytest.raises(FsglError, match="is a folder"):
        export_mitsuba(default_scene(), tmp_path / "scene.xml")


def test_dict_without_objects_loads() -> None:
    scene = Scene(Camera(width=4, height=3), Environment(constant=(1, 1, 1)))
    loaded = mi.load_dict(mitsuba_scene_dict(scene, spp=1))
    assert len(loaded.shapes()) == 0 and len(loaded.emitters()) == 1


def test_the_fingerprint_changes_with_anything_mitsuba_is_given(tmp_path):
    """Equal scenes, equal fingerprints; a vertex, a texel, the sample count, the camera
    or a material parameter changes it (tests/mitsuba_reference.py keys stored renders by it)."""
    scene = load_scene(DEFAULT_SCENE).with_overrides(width=32, height=24)
    base = mitsuba_scene_fingerprint(scene, 16)
    assert mitsuba_scene_fingerprint(load_scene(DEFAULT_SCENE).with_overrides(width=32, height=24), 16) == base
    knot = scene.objects[1]

    def with_knot(changed: SceneObject) -> Scene:  # the other objects as they are
        return replace(scene, objects=(scene.objects[0], changed, *scene.objects[2:]))

    vertices = knot.mesh.vertices.copy()
    vertices[7, 1] += np.float32(1e-3)
    radiance = EnvironmentMap.load(replace(scene.environment, scale=1.0)).radiance.copy()
    radiance[3, 5, 0] += 1e-3
    write_image(tmp_path / "map.exr", radiance)
    texel = scene.with_overrides(environment=replace(scene.environment, path=tmp_path / "map.exr"))
    others = [mitsuba_scene_fingerprint(scene, 17), mitsuba_scene_fingerprint(scene.with_overrides(width=33), 16),
              mitsuba_scene_fingerprint(with_knot(replace(knot, mesh=replace(knot.mesh, vertices=vertices))), 16),
              mitsuba_scene_fingerprint(texel, 16),
              mitsuba_scene_fingerprint(with_knot(replace(knot, albedo=(0.7, 0.3, 0.21))), 16)]
    assert len({base, *others}) == len(others) + 1
