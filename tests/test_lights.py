"""Punctual lights (fsgl/lights.py, glsl/lighting/punctual.glsl): the irradiance each kind
gives, its shadows in every visibility mode, and the ways in (scene file, glTF, pyrender).

Under a black sky a diffuse surface lit by one light is exactly albedo/π · max(0, n·ωl) · E
(fsgl.lights.irradiance, the GLSL's numpy twin), with no noise: every sampler adds the
lights' share outside its estimate. Mitsuba's emitters: tests/test_reference_mitsuba.py.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from fsgl.errors import FsglError
from fsgl.lights import Light, irradiance
from fsgl.mesh import Mesh
from fsgl.model import scene_from_model
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene, object_matrix
from fsgl.scene_writer import save_scene

from gltf_files import quad_gltf

NIGHT = Environment(constant=(0.0, 0.0, 0.0))
ALBEDO = (0.6, 0.5, 0.4)
GROUND = Mesh.create(np.array([[-2, 0, -2], [2, 0, -2], [2, 0, 2], [-2, 0, 2]], np.float64),
                     np.array([[0, 2, 1], [0, 3, 2]]), source="test ground")
CAMERA = Camera((0.0, 3.0, 2.5), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 60.0, 48, 40)
pytestmark = pytest.mark.filterwarnings("ignore:.*the environment is black")


def box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Mesh:
    """An axis-aligned box, outward faces."""
    import trimesh
    mesh = trimesh.creation.box(bounds=np.array([lo, hi], np.float64))
    return Mesh.create(mesh.vertices, mesh.faces, source="test box")


def lit_ground(gl_ctx, light: Light, extra: tuple[SceneObject, ...] = (), visibility: str = "exact",
               sampler: str = "fs-product") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ground under ``light`` alone: the image, the predicted radiance where the
    ground is seen unoccluded, and where the ground is seen."""
    scene = Scene(CAMERA, NIGHT, (SceneObject(GROUND, albedo=ALBEDO, name="ground"), *extra), (light,))
    renderer = Renderer(scene, gl_ctx)
    image = renderer.render(sampler, 16, visibility=visibility, pixel_filter="center", aa=1)  # exact per pixel centre
    aovs = renderer.aovs(["position", "object", "coverage"])
    renderer.release()
    to_light, _, irradiance_ = irradiance(light, aovs["position"])
    predicted = np.asarray(ALBEDO) / math.pi * np.clip(to_light[..., 1], 0.0, None)[..., None] * irradiance_
    return image, predicted, (aovs["object"] == 0) & (aovs["coverage"] == 1.0)


LIGHTS = {
    "directional": Light("directional", 2.5, color=(1.0, 0.9, 0.7), direction=(-1.0, -2.0, -0.5)),
    "point": Light("point", 3.0, position=(0.3, 1.0, 0.2)),
    "point with range": Light("point", 3.0, position=(0.3, 1.0, 0.2), range=2.0),
    # The cones put the falloff ramp across the middle of the view.
    "spot": Light("spot", 6.0, position=(0.0, 1.5, 0.0), direction=(0.2, -1.0, 0.1),
                  inner_cone_deg=15.0, outer_cone_deg=40.0),
}


@pytest.mark.parametrize("name", LIGHTS)
def test_a_light_gives_its_irradiance_exactly(gl_ctx, name):
    """E = intensity·cos/d² (point), the range window, the spot's cone ramp, the sun's
    constant irradiance: the image is the numpy twin's to float precision."""
    image, predicted, ground = lit_ground(gl_ctx, LIGHTS[name])
    assert ground.sum() > 1000 and predicted[ground].max() > 0.05
    np.testing.assert_allclose(image[ground], predicted[ground], rtol=2e-5, atol=1e-6)
    if name in ("spot", "point with range"):  # the falloff reaches 0 inside the view
        assert (predicted[ground] == 0).any() and (predicted[ground] > 0).any()


def test_spot_ramp_is_gltfs_square_of_the_cosine_ramp():
    spot = Light("spot", 1.0, position=(0.0, 0.0, 0.0), direction=(0.0, 0.0, -1.0),
                 inner_cone_deg=10.0, outer_cone_deg=30.0)
    angles = np.radians([0.0, 10.0, 20.0, 30.0, 35.0])
    points = np.stack([np.sin(angles), np.zeros(5), -np.cos(angles)], axis=-1)  # at distance 1
    _, distance, e = irradiance(spot, points)
    np.testing.assert_allclose(distance, 1.0)
    ramp = (math.cos(math.radians(20)) - math.cos(math.radians(30))) / (math.cos(math.radians(10)) - math.cos(math.radians(30)))
    np.testing.assert_allclose(e[:, 0], [1.0, 1.0, ramp ** 2, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("visibility", ["exact", "voxel", "cube"])
def test_shadow_rays_stop_at_the_light(gl_ctx, visibility):
    """A box between the point light and the ground casts a shadow; a box beyond the light
    (farther from the ground than the light) casts none, in every visibility mode."""
    light = Light("point", 3.0, position=(0.0, 1.0, 0.0))
    between = SceneObject(box((-0.25, 0.4, -0.25), (0.25, 0.5, 0.25)), name="between")
    # Above the light: the shadow ray of a ground point with |x|, |z| < 1 would reach it
    # past the light (at (-0.3 x, 1.3, -0.3 z)).
    beyond = SceneObject(box((-0.3, 1.3, -0.3), (0.3, 1.4, 0.3)), name="beyond")
    image, predicted, ground = lit_ground(gl_ctx, light, (between, beyond), visibility)
    position = renderer_positions(gl_ctx, (between, beyond))
    # The umbra: the box's bottom face (y = 0.4, |x|, |z| < 0.25) seen from the light
    # covers |x|, |z| < 0.42 of the ground; the camera sees part of it past the box.
    umbra = ground & (np.abs(position[..., 0]) < 0.35) & (np.abs(position[..., 2]) < 0.35)
    assert umbra.sum() > 5 and predicted[umbra].min() > 0.1
    assert image[umbra].max() == 0.0
    # Away from the shadow (|x| < 0.5 at most) and within the reach of the beyond box: lit
    # as if there were no boxes.
    lit = ground & (np.abs(position[..., 0]) > 0.7) & (np.abs(position[..., 0]) < 0.95) & (np.abs(position[..., 2]) < 0.95)
    assert lit.sum() > 50
    tolerance = 1e-4 if visibility == "exact" else 0.02  # voxel and cube: their approximations
    close = np.abs(image[lit] - predicted[lit]) <= tolerance * predicted[lit].max()
    assert close.mean() > (0.999 if visibility == "exact" else 0.97), close.mean()


def renderer_positions(gl_ctx, extra: tuple[SceneObject, ...]) -> np.ndarray:
    scene = Scene(CAMERA, NIGHT, (SceneObject(GROUND, albedo=ALBEDO, name="ground"), *extra))
    renderer = Renderer(scene, gl_ctx)
    position = renderer.aovs(["position"])["position"]
    renderer.release()
    return position


@pytest.mark.parametrize("sampler", ["brdf", "reference", "fs"])
def test_every_sampler_adds_the_lights(gl_ctx, sampler):
    image, predicted, ground = lit_ground(gl_ctx, LIGHTS["point"], sampler=sampler)
    np.testing.assert_allclose(image[ground], predicted[ground], rtol=2e-5, atol=1e-6)


def test_glossy_surface_gets_the_bsdf_toward_the_light(gl_ctx):
    """A conductor's highlight: f·cos toward the light (fsgl.materials' numpy BSDF) × E."""
    from fsgl.materials import Conductor
    light = LIGHTS["point"]
    scene = Scene(CAMERA, NIGHT, (SceneObject(GROUND, name="ground", material=Conductor(0.3, (0.9, 0.8, 0.7))),),
                  (light,))
    renderer = Renderer(scene, gl_ctx)
    image = renderer.render("fs-product", 16, aa=1)
    aovs = renderer.aovs(["position", "normal", "coverage"])
    renderer.release()
    covered = aovs["coverage"] == 1.0
    predicted = lit_by(scene.objects[0], light, CAMERA.eye, aovs["position"], aovs["normal"], covered)
    assert predicted[covered].max() > 5 * np.median(predicted[covered])  # a highlight
    np.testing.assert_allclose(image[covered], predicted[covered], rtol=1e-4, atol=1e-6)


def lit_by(obj: SceneObject, light: Light, eye: tuple[float, float, float], position: np.ndarray,
           normal: np.ndarray, covered: np.ndarray) -> np.ndarray:
    """f·cos toward ``light`` × its E at each covered pixel seen from ``eye``, by
    fsgl.materials' numpy BSDF (one material: ``obj``'s), unoccluded; 0 elsewhere."""
    from fsgl.materials.bsdf import Bsdf
    to_light, _, e = irradiance(light, position)
    radiance = np.zeros(position.shape)
    for row, column in zip(*np.nonzero(covered)):
        wo = np.asarray(eye, np.float64) - position[row, column]
        bsdf = Bsdf.at(obj.bsdf.gpu(), normal[row, column], wo / np.linalg.norm(wo))
        radiance[row, column] = bsdf.eval(to_light[row, column][None])[0] * e[row, column]
    return radiance


def test_scene_file_lights_load_and_save_back(tmp_path):
    scene_file = tmp_path / "night.toml"
    scene_file.write_text("""
[camera]
eye = [0, 3, 2.5]
target = [0, 0, 0]
[environment]
constant = [0, 0, 0]
[[light]]
type = "spot"
name = "lamp"
color = [1, 0.5, 0.25]
intensity = 40
position = [0, 2, 0]
direction = [0, -1, 0]
range = 10
inner_cone_deg = 10
outer_cone_deg = 20
[[light]]
type = "directional"
intensity = 2
direction = [-1, -1, 0]
""")
    scene = load_scene(scene_file)
    assert scene.lights == (Light("spot", 40.0, (1.0, 0.5, 0.25), (0.0, 2.0, 0.0), (0.0, -1.0, 0.0), 10.0, 10.0, 20.0, "lamp"),
                            Light("directional", 2.0, direction=(-1.0, -1.0, 0.0), name="light2"))
    save_scene(scene, tmp_path / "saved.toml")
    assert load_scene(tmp_path / "saved.toml").lights == scene.lights


@pytest.mark.parametrize("table, message", [
    ('type = "area"', "needs type = one of directional, point, spot"),
    ('type = "point"\nintensity = -1', "intensity must be finite and >= 0"),
    ('type = "spot"\ninner_cone_deg = 50\nouter_cone_deg = 40', "0 <= inner_cone_deg <= outer_cone_deg <= 90"),
    ('type = "directional"\ndirection = [0, 0, 0]', "direction is zero"),
    ('type = "point"\nrange = 0', "range must be a finite number > 0"),
    ('type = "point"\nwatts = 3', "unknown key watts"),
])
def test_bad_lights_are_one_line_errors(tmp_path, table, message):
    scene_file = tmp_path / "bad.toml"
    scene_file.write_text(f"[environment]\nconstant = [0, 0, 0]\n[[light]]\n{table}\n")
    with pytest.raises(FsglError, match=message) as caught:
        load_scene(scene_file)
    assert "\n" not in str(caught.value)


def lamp_gltf(tmp_path, lights: list[dict], nodes: list[dict]):
    """The test quad (z = 0, facing +z) with KHR_lights_punctual ``lights`` on ``nodes``
    (added after the quad's node, all roots of the scene)."""
    path = quad_gltf(tmp_path / "lamp.gltf", {"pbrMetallicRoughness": {"baseColorFactor": [*ALBEDO, 1.0],
                                                                        "metallicFactor": 0.0}})
    gltf = json.loads(path.read_text())
    gltf["extensionsUsed"] = ["KHR_lights_punctual"]
    gltf["extensions"] = {"KHR_lights_punctual": {"lights": lights}}
    first = len(gltf["nodes"])
    gltf["nodes"] += nodes
    gltf["scenes"][0]["nodes"] += [first + k for k, node in enumerate(nodes) if not node.pop("child", False)]
    path.write_text(json.dumps(gltf))
    return path


def test_gltf_lights_are_placed_by_their_nodes(tmp_path):
    """A spot on a child node: its parent's translation and its own turn (-90° about X:
    -Z becomes -Y) place it; the file's cones are radians; the up turn applies last."""
    half = math.sqrt(0.5)
    path = lamp_gltf(tmp_path, [{"type": "spot", "name": "lamp", "color": [1, 0.5, 0.5], "intensity": 12,
                                 "range": 5, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}},
                                {"type": "directional", "intensity": 3}],
                     [{"translation": [0.5, 0.5, 1.0], "children": [2]},
                      {"child": True, "rotation": [-half, 0, 0, half], "translation": [0, 1, 0],
                       "extensions": {"KHR_lights_punctual": {"light": 0}}},
                      {"extensions": {"KHR_lights_punctual": {"light": 1}}}])
    lamp, sun = scene_from_model(path, ground=False).lights
    np.testing.assert_allclose(lamp.position, (0.5, 1.5, 1.0), atol=1e-12)
    np.testing.assert_allclose(lamp.unit_direction, (0.0, -1.0, 0.0), atol=1e-12)
    assert (lamp.name, lamp.kind, lamp.intensity, lamp.range) == ("lamp", "spot", 12.0, 5.0)
    assert lamp.color == (1.0, 0.5, 0.5)
    assert lamp.inner_cone_deg == pytest.approx(math.degrees(0.2)) and lamp.outer_cone_deg == pytest.approx(math.degrees(0.6))
    np.testing.assert_allclose(sun.unit_direction, (0.0, 0.0, -1.0), atol=1e-12)
    turned, _ = scene_from_model(path, ground=False, up="+z").lights  # (x, y, z) -> (x, z, -y)
    np.testing.assert_allclose(turned.position, (0.5, 1.0, -1.5), atol=1e-12)
    np.testing.assert_allclose(turned.unit_direction, (0.0, 0.0, 1.0), atol=1e-12)


def test_gltf_point_light_lights_the_model(gl_ctx, tmp_path):
    """The file's lamp, 1 above the quad's centre, under a black sky: the quad's pixels are
    its glTF BSDF toward the lamp × I/d², through the model path (scene_from_model)."""
    path = lamp_gltf(tmp_path, [{"type": "point", "intensity": 2.0}],
                     [{"translation": [0.5, 0.5, 1.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}])
    scene = replace(scene_from_model(path, ground=False, width=40, height=40), environment=NIGHT)
    renderer = Renderer(scene, gl_ctx)
    image = renderer.render("fs-product", 16, aa=1)
    aovs = renderer.aovs(["position", "normal", "coverage"])
    renderer.release()
    covered = aovs["coverage"] == 1.0
    predicted = lit_by(scene.objects[0], scene.lights[0], scene.camera.eye, aovs["position"], aovs["normal"], covered)
    assert covered.sum() > 200
    np.testing.assert_allclose(image[covered], predicted[covered], rtol=1e-4, atol=1e-6)


def test_a_gltf_light_of_unknown_type_is_a_one_line_error(tmp_path):
    path = lamp_gltf(tmp_path, [{"type": "area", "intensity": 1.0}],
                     [{"extensions": {"KHR_lights_punctual": {"light": 0}}}])
    with pytest.raises(FsglError, match="lamp.gltf: light 'light0': unknown kind 'area'"):
        scene_from_model(path, ground=False)


def test_from_pyrender_maps_its_lights():
    pyrender = pytest.importorskip("pyrender")
    import trimesh
    scene = pyrender.Scene()
    scene.add(pyrender.Mesh.from_trimesh(trimesh.creation.box()))
    pose = object_matrix((1.0, 2.0, 3.0), (-90.0, 0.0, 0.0), 1.0)  # -Z turned to -Y
    scene.add(pyrender.SpotLight(color=[1.0, 0.5, 0.25], intensity=7.0, innerConeAngle=0.1, outerConeAngle=0.5,
                                 range=9.0), pose=pose, name="lamp")
    scene.add(pyrender.DirectionalLight(intensity=2.0), pose=np.eye(4))
    scene.add(pyrender.PointLight(intensity=4.0), pose=object_matrix((0.0, 5.0, 0.0), (0, 0, 0), 1.0))
    lights = {light.kind: light for light in Scene.from_pyrender(scene, NIGHT).lights}
    spot = lights["spot"]
    assert spot.name == "lamp" and spot.intensity == 7.0 and spot.range == 9.0 and spot.color == (1.0, 0.5, 0.25)
    np.testing.assert_allclose(spot.position, (1.0, 2.0, 3.0))
    np.testing.assert_allclose(spot.unit_direction, (0.0, -1.0, 0.0), atol=1e-12)
    assert spot.outer_cone_deg == pytest.approx(math.degrees(0.5))
    np.testing.assert_allclose(lights["directional"].unit_direction, (0.0, 0.0, -1.0))
    assert lights["point"].position == (0.0, 5.0, 0.0) and lights["point"].intensity == 4.0


def test_cli_renders_lists_and_saves_a_gltf_s_lights(tmp_path, capsys):
    """`fsgl render` lights the model by the file's lamp, `fsgl info` lists it, and
    `--save-scene` writes it as a [[light]] that loads back."""
    from fsgl.cli import main
    from fsgl.image_io import read_image
    path = lamp_gltf(tmp_path, [{"type": "spot", "name": "lamp", "intensity": 30.0,
                                 "spot": {"outerConeAngle": 0.3}}],
                     [{"translation": [0.5, 0.5, 1.5], "extensions": {"KHR_lights_punctual": {"light": 0}}}])
    common = ["--spp", "2", "--width", "32", "--height", "32", "--quiet", "--no-ground"]
    assert main(["render", str(path), *common, "-o", str(tmp_path / "lit.exr"),
                 "--save-scene", str(tmp_path / "lit.toml")]) == 0
    assert main(["info", str(path)]) == 0
    assert "0  'lamp'  spot, 30 x [1.0, 1.0, 1.0], at [0.5, 0.5, 1.5], shining [0.0, 0.0, -1.0], cones 0-17.19 deg" \
        in capsys.readouterr().out
    saved = load_scene(tmp_path / "lit.toml")
    assert saved.lights == scene_from_model(path, ground=False).lights
    unlit = tmp_path / "unlit.gltf"
    unlit.write_text(path.read_text().replace('"intensity": 30.0', '"intensity": 0.0'))
    assert main(["render", str(unlit), *common, "-o", str(tmp_path / "unlit.exr")]) == 0
    lit, dark = read_image(tmp_path / "lit.exr"), read_image(tmp_path / "unlit.exr")
    centre = (slice(12, 20), slice(12, 20))  # the spot's disc on the quad
    assert lit[centre].mean() > dark[centre].mean() + 0.5


def test_the_night_scene_renders_by_its_lamps_without_a_warning(gl_ctx):
    """assets/scenes/night.toml: a black sky (no 'the environment is black' warning when
    lights are there), lit by its spot and its moon."""
    import warnings
    from fsgl.resources import ASSETS_DIR
    scene = load_scene(ASSETS_DIR / "scenes" / "night.toml").with_overrides(width=64, height=48)
    assert [light.kind for light in scene.lights] == ["spot", "directional"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        renderer = Renderer(scene, gl_ctx)
    image = renderer.render("fs-product", 8)
    renderer.release()
    renderer = Renderer(replace(scene, lights=scene.lights[1:]), gl_ctx)
    moonlit = renderer.render("fs-product", 8)
    renderer.release()
    assert np.isfinite(image).all() and image.max() > 0.1
    assert image.mean() > 3 * moonlit.mean() > 0


def test_equal_cones_are_a_hard_edged_spot():
    """Blender's glTF export writes a spot without blend as innerConeAngle = outerConeAngle:
    read as a hard edge (the ramp's floor, MIN_CONE_GAP in cos), not refused."""
    spot = Light("spot", 1.0, direction=(0.0, 0.0, -1.0), inner_cone_deg=30.0, outer_cone_deg=30.0)
    angles = np.radians([0.0, 29.0, 31.0])
    _, _, e = irradiance(spot, np.stack([np.sin(angles), np.zeros(3), -np.cos(angles)], axis=-1))
    np.testing.assert_allclose(e[:, 0], [1.0, 1.0, 0.0])
