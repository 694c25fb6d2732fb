"""Model files as scenes: the framing rule, glTF nodes and colours, the ground, --save-scene,
the three commands and the top-level API (fsgl.model, fsgl.scene_writer, fsgl/__init__.py).

The models are made here with trimesh's exporters, in tmp_path."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh
from trimesh.visual.material import PBRMaterial

import fsgl
from fsgl.cli import build_parser, main
from fsgl.errors import FsglError
from fsgl.image_io import read_image
from fsgl.model import MODEL_SUFFIXES, UP_ROTATIONS, load_scene, scene_from_model
from fsgl.scene import FRAMING_MARGIN, Camera, Environment, framing_camera
from fsgl.scene_writer import save_scene
from test_viewer import fsgl_view, xdisplay  # noqa: F401 (xdisplay: the Xvfb fixture, used by name)

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--width", "48", "--height", "36", "--spp", "4", "--quiet"]
WHITE = Environment(constant=(1.0, 1.0, 1.0))
INSIDE = 1.0 - 2.0 * FRAMING_MARGIN  # the margin on both sides, in normalised device coordinates
RED, BLUE = (0.8, 0.2, 0.1), (0.1, 0.3, 0.9)


def cylinder(axis: int, length: float = 10.0, radius: float = 0.15) -> trimesh.Trimesh:
    """A cylinder along world axis 0, 1 or 2 (trimesh makes them along z)."""
    mesh = trimesh.creation.cylinder(radius=radius, height=length)
    order = {0: [2, 1, 0], 1: [0, 2, 1], 2: [0, 1, 2]}[axis]
    return trimesh.Trimesh(mesh.vertices[:, order], mesh.faces[:, ::-1] if axis != 2 else mesh.faces)


def coloured(mesh: trimesh.Trimesh, rgb: tuple[float, float, float]) -> trimesh.Trimesh:
    """``mesh`` with a glTF material of base colour ``rgb``, metallic 0 and roughness 1 written
    out: without them glTF's defaults (metallic 1, roughness 1) make it a coloured metal."""
    mesh = mesh.copy()
    material = PBRMaterial(baseColorFactor=[*rgb, 1.0], metallicFactor=0.0, roughnessFactor=1.0)
    mesh.visual = trimesh.visual.TextureVisuals(material=material)
    return mesh


def node_transforms() -> tuple[np.ndarray, np.ndarray]:
    red = trimesh.transformations.translation_matrix([1.2, 0.0, 0.0])
    blue = trimesh.transformations.compose_matrix(scale=[0.5, 1.5, 0.5], angles=[0.0, 0.6, 0.3],
                                                  translate=[-1.0, 0.8, -0.3])
    return red, blue


def two_mesh_gltf(folder: Path, suffix: str = ".glb") -> Path:
    """A box (RED) and a cylinder (BLUE), each placed by its node's transform."""
    red_node, blue_node = node_transforms()
    scene = trimesh.Scene()
    scene.add_geometry(coloured(trimesh.creation.box(), RED), node_name="red", transform=red_node)
    scene.add_geometry(coloured(trimesh.creation.cylinder(radius=0.4, height=1.0), BLUE), node_name="blue",
                       transform=blue_node)
    path = folder / f"two{suffix}"
    scene.export(path)
    return path


def model_file(folder: Path, mesh: trimesh.Trimesh, suffix: str) -> Path:
    path = folder / f"model{suffix}"
    mesh.export(path)
    return path


def ndc(camera: Camera, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised device (x, y) of world points through the renderer's matrices, and their w."""
    clip = np.c_[points, np.ones(len(points))] @ (camera.projection_matrix(1e-3, 1e7) @ camera.view_matrix()).T
    return clip[:, :2] / clip[:, 3:], clip[:, 3]


def white_render(scene, ctx) -> np.ndarray:
    """Under a white constant sky: background 1, an unshadowed surface its albedo (pixel
    centres: anti-aliasing would blend an edge pixel with the background)."""
    return fsgl.render(replace(scene, environment=WHITE), "brdf", spp=4, ctx=ctx, aa=1)


# -- the framing rule ---------------------------------------------------------------------------

FRAMED = {
    "box": trimesh.creation.box().vertices,
    "long along x": cylinder(0).vertices,
    "tall": cylinder(1).vertices,
    "long along z": cylinder(2).vertices,
    "flat plate": trimesh.creation.box(extents=(5.0, 0.01, 3.0)).vertices,
    "tiny and far from the origin": trimesh.creation.box().vertices * 1e-3 + [1e4, -50.0, 3.0],
    "point cloud": np.random.default_rng(3).normal(size=(500, 3)) * [3.0, 0.5, 1.0],
}
SIZES = [(512, 384), (400, 400), (640, 360), (200, 400), (900, 300)]


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("name", list(FRAMED))
def test_framing_keeps_every_vertex_inside_the_margin_and_fills_the_frame(name, size):
    points = FRAMED[name]
    camera = framing_camera(points, *size)
    xy, w = ndc(camera, points)
    assert (w > 0).all()  # every point in front of the eye
    assert np.abs(xy).max() <= INSIDE + 1e-9  # inside the frame with the margin to spare
    extent = (xy.max(axis=0) - xy.min(axis=0)) / 2.0
    tight = int(np.argmax(extent))
    assert extent[tight] >= 0.98 * INSIDE  # fills the frame up to the margin on one axis
    assert abs(xy[:, tight].max() + xy[:, tight].min()) / 2.0 < 0.01  # centred along it
    assert camera.fov_y == 38.0 and camera.up == (0.0, 1.0, 0.0)


def test_a_model_seen_end_on_stays_in_front_of_the_eye():
    """Points on the view axis need no distance for the margin: the eye keeps a tenth of
    the model's radius from the nearest."""
    to_eye = np.subtract(*(lambda c: (c.eye, c.target))(framing_camera(trimesh.creation.box().vertices)))
    stick = np.outer(np.linspace(0.0, 2.0, 20), to_eye / np.linalg.norm(to_eye))
    camera = framing_camera(stick)
    xy, w = ndc(camera, stick)
    assert np.abs(xy).max() <= INSIDE and w.min() == pytest.approx(0.1 * np.linalg.norm(stick[-1]) / 2)


def test_framing_looks_three_quarters_from_above():
    camera = framing_camera(trimesh.creation.box().vertices)
    to_eye = np.subtract(camera.eye, camera.target)
    to_eye /= np.linalg.norm(to_eye)
    assert np.degrees(np.arcsin(to_eye[1])) == pytest.approx(25.0)                 # above
    assert np.degrees(np.arctan2(to_eye[0], to_eye[2])) == pytest.approx(35.0)     # front right


def test_rendered_models_stay_inside_the_margin(tmp_path, gl_ctx):
    """The same, through the renderer: no model pixel in the margin band, at several aspects."""
    path = model_file(tmp_path, cylinder(0, length=6.0, radius=0.4), ".ply")
    for width, height in [(48, 36), (40, 40), (64, 24), (24, 48)]:
        image = white_render(scene_from_model(path, ground=False, width=width, height=height), gl_ctx)
        model = image.max(axis=2) < 0.9  # background is 1, the model at most its albedo 0.8
        rows, cols = np.nonzero(model)
        band_x, band_y = int(FRAMING_MARGIN * width) - 1, int(FRAMING_MARGIN * height) - 1
        span = max((cols.max() - cols.min() + 1) / width, (rows.max() - rows.min() + 1) / height)
        assert span > 0.75, (width, height)  # most of the frame along one axis
        assert cols.min() >= band_x and cols.max() < width - band_x, (width, height)
        assert rows.min() >= band_y and rows.max() < height - band_y, (width, height)


# -- model files ---------------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl", ".off", ".glb"])
def test_every_format_renders_framed_on_a_ground(tmp_path, gl_ctx, suffix):
    path = model_file(tmp_path, trimesh.creation.box(extents=(1.0, 0.5, 2.0)), suffix)
    scene = load_scene(path, width=48, height=36)
    assert [o.name for o in scene.objects] == ["model", "ground"]
    model, ground = (o.world_mesh() for o in scene.objects)
    np.testing.assert_allclose(model.bounds, [[-0.5, -0.25, -1.0], [0.5, 0.25, 1.0]], atol=1e-6)
    assert ground.bounds[1, 1] < -0.25 < ground.bounds[1, 1] + 1e-2  # just under the model
    assert np.ptp(ground.bounds[:, 0]) > 20 * np.ptp(model.bounds[:, 0])
    assert scene.objects[0].source == path and scene.camera.width == 48
    image = fsgl.render(scene, "brdf", spp=4, ctx=gl_ctx)
    assert image.shape == (36, 48, 3) and np.isfinite(image).all() and image.max() > 0


def test_gltf_keeps_its_meshes_node_transforms_and_base_colours(tmp_path):
    for suffix in (".glb", ".gltf"):
        path = two_mesh_gltf(tmp_path, suffix)
        scene = scene_from_model(path, ground=False, width=64, height=48)
        objects = {o.name: o for o in scene.objects}
        assert sorted(objects) == ["blue", "red"]
        np.testing.assert_allclose(objects["red"].albedo, RED, atol=0.5 / 255)   # trimesh keeps 8 bits
        np.testing.assert_allclose(objects["blue"].albedo, BLUE, atol=0.5 / 255)
        red_node, blue_node = node_transforms()
        np.testing.assert_allclose(objects["red"].matrix, red_node, atol=1e-6)
        np.testing.assert_allclose(objects["blue"].matrix, blue_node, atol=1e-6)
        box = trimesh.creation.box()
        np.testing.assert_allclose(objects["red"].world_mesh().bounds, box.bounds + [1.2, 0, 0], atol=1e-6)


def test_gltf_colours_come_through_to_the_pixels(tmp_path, gl_ctx):
    """glTF's dielectric (metallic 0) is a Lambertian lobe of the base colour under a grey
    specular one (F0 0.04, Schlick: the same in r, g and b), so under a white sky a pixel is
    a * base colour + b * white, a > 0 and b >= 0, for its own mesh's colour and not the other's."""
    scene = scene_from_model(two_mesh_gltf(tmp_path), ground=False, width=64, height=48)
    image = white_render(scene, gl_ctx).reshape(-1, 3).astype(np.float64)
    model = (image.max(axis=1) < 0.95) & (image.max(axis=1) > 0)  # black: every sample shadowed
    counts = []
    for rgb in (RED, BLUE):
        # Columns: the base colour as trimesh keeps it (8 bits; half to even, as numpy), white.
        basis = np.array([np.round(np.asarray(rgb) * 255.0) / 255.0, (1.0, 1.0, 1.0)]).T
        (a, b), *_ = np.linalg.lstsq(basis, image[model].T, rcond=None)
        residual = np.linalg.norm(image[model] - (basis @ np.array([a, b])).T, axis=1)
        fits = (residual < 1e-4 * np.linalg.norm(image[model], axis=1)) & (a > 0) & (b > -1e-6)
        counts.append(int(fits.sum()))
    assert min(counts) > 50 and sum(counts) == model.sum()  # both meshes, each pixel one of them


def test_no_ground_leaves_it_out(tmp_path, gl_ctx):
    path = model_file(tmp_path, trimesh.creation.box(), ".obj")
    with_ground, without = (scene_from_model(path, ground=g, width=48, height=36) for g in (True, False))
    assert [o.name for o in without.objects] == ["model"] and len(with_ground.objects) == 2
    assert with_ground.camera == without.camera  # framed on the model alone
    bottom_with, bottom_without = (white_render(s, gl_ctx)[-1] for s in (with_ground, without))
    assert (bottom_without > 0.999).all()           # the sky under the model
    assert (bottom_with < 0.61).all()               # the ground: albedo 0.6, partly shadowed


def scene_of(*argv: str) -> fsgl.Scene:
    """The scene that `fsgl render ARGV` renders (and saves, with --save-scene), without rendering it."""
    from fsgl.arguments import load_scene_argument
    args = build_parser().parse_args(["render", *argv])
    return load_scene_argument(args, args.env)


def test_default_environment_unless_env_is_given(tmp_path):
    """A model: the default sky as the default scene has it (scale 0.3), but a map given
    with --env at scale 1 and rotation 0 unless --env-scale / --env-rotation say otherwise;
    a scene file keeps its own scale and rotation under --env."""
    path = model_file(tmp_path, trimesh.creation.box(), ".stl")
    scene = load_scene(path)
    default = fsgl.load_scene(ROOT / "assets" / "scenes" / "default.toml").environment
    assert default.scale == 0.3
    assert (Path(os.path.normpath(scene.environment.path)), scene.environment.scale) == \
        (Path(os.path.normpath(default.path)), default.scale)
    overcast, saved = ROOT / "assets" / "env" / "overcast.exr", tmp_path / "s.toml"
    env = scene_of(str(path), "--env", str(overcast), "--save-scene", str(saved)).environment
    assert env == Environment(path=overcast)  # scale 1, rotation 0
    assert fsgl.load_scene(saved).environment == env  # and so --save-scene writes it
    env = scene_of(str(path), "--env", "sky.exr", "--env-scale", "2", "--env-rotation", "30").environment
    assert (env.path, env.scale, env.rotation_deg) == (Path("sky.exr"), 2.0, 30.0)
    assert scene_of(str(path), "--env-scale", "2").environment == replace(scene.environment, scale=2.0)
    for scene_file in ([], [str(ROOT / "assets" / "scenes" / "default.toml")]):  # the embedded default too
        env = scene_of(*scene_file, "--env", "sky.exr").environment
        assert env == replace(default, path=Path("sky.exr"))
        assert scene_of(*scene_file, "--env", "sky.exr", "--env-scale", "2").environment.scale == 2.0


# -- --up ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("up", list(UP_ROTATIONS))
def test_each_up_axis_is_turned_to_plus_y_by_a_rotation(tmp_path, up):
    rotation = np.array(UP_ROTATIONS[up], dtype=np.float64)
    axis = np.zeros(3)
    axis["xyz".index(up[1])] = 1.0 if up[0] == "+" else -1.0
    np.testing.assert_array_equal(rotation @ axis, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(rotation @ rotation.T, np.eye(3))
    assert np.linalg.det(rotation) == 1.0  # no mirror
    for model in (two_mesh_gltf(tmp_path), model_file(tmp_path, trimesh.creation.box(), ".obj")):
        plain, turned = scene_from_model(model, ground=False), scene_from_model(model, ground=False, up=up)
        for before, after in zip(plain.objects, turned.objects):  # every object, before its own placement
            np.testing.assert_array_equal(after.matrix[:3], np.c_[rotation, np.zeros(3)] @ before.matrix)
    if up == "+z":  # Blender's glTF exporter: (x, y, z) -> (x, z, -y)
        np.testing.assert_array_equal(rotation @ [1.0, 2.0, 3.0], [1.0, 3.0, -2.0])


def torus_knot_turned(folder: Path, up: str) -> Path:
    """assets/meshes/torus_knot.ply (Y-up) turned so that its +Y lies along ``up``."""
    knot = trimesh.load(ROOT / "assets" / "meshes" / "torus_knot.ply", process=False)
    inverse = np.array(UP_ROTATIONS[up], dtype=np.float64).T
    path = folder / f"knot{up}.ply"
    trimesh.Trimesh(knot.vertices @ inverse.T, knot.faces, vertex_normals=knot.vertex_normals @ inverse.T,
                    process=False).export(path)
    return path


@pytest.mark.parametrize("up", [u for u in UP_ROTATIONS if u != "+y"])
def test_a_turned_copy_with_up_renders_as_the_y_up_model(tmp_path, gl_ctx, up):
    """Under the default sky, ground included: the same vertices and camera, bit for bit
    (the turn only permutes and negates coordinates), and the same image within float32
    rounding, since the normals are renormalised with their squares summed in another
    order (on llvmpipe the images come out bit-identical)."""
    original = scene_from_model(ROOT / "assets" / "meshes" / "torus_knot.ply", width=32, height=24)
    copy = torus_knot_turned(tmp_path, up)
    turned = fsgl.load_scene(copy, width=32, height=24, up=up)
    assert turned.camera == original.camera
    for before, after in zip(original.objects, turned.objects):
        np.testing.assert_array_equal(before.world_mesh().vertices, after.world_mesh().vertices)
        np.testing.assert_allclose(before.world_mesh().normals, after.world_mesh().normals, rtol=0, atol=1e-6)
    # Pixel centres: anti-aliasing's edge test (a 20 degree normal turn) may decide a
    # pixel the other way for normals 1e-6 apart.
    expected = fsgl.render(original, "brdf", spp=4, ctx=gl_ctx, aa=1)
    np.testing.assert_allclose(fsgl.render(turned, "brdf", spp=4, ctx=gl_ctx, aa=1), expected, rtol=0, atol=1e-6)
    lying = fsgl.render(scene_from_model(copy, width=32, height=24), "brdf", spp=4, ctx=gl_ctx)
    assert np.abs(lying - expected).max() > 0.05  # without --up it lies on its side (or upside down)


def test_unknown_up_is_a_one_line_error(tmp_path, capsys):
    path = model_file(tmp_path, trimesh.creation.box(), ".obj")
    with pytest.raises(FsglError, match=r"unknown up axis 'sideways': expected one of \+y, -y, \+z, -z, \+x, -x"):
        scene_from_model(path, up="sideways")
    with pytest.raises(FsglError, match="for a model file"):
        fsgl.load_scene(ROOT / "assets" / "scenes" / "default.toml", up="+z")
    assert build_parser().parse_args(["render", str(path), "--up", "-Z"]).up == "-z"  # not taken for an option
    with pytest.raises(SystemExit) as exited:
        main(["render", str(path), "--up", "z+", *SMALL])
    err = capsys.readouterr().err
    assert exited.value.code == 2 and err.startswith("fsgl: ") and err.count("\n") == 1
    assert "unknown up axis 'z+'" in err


@pytest.mark.parametrize("name, content, message", [
    ("scene.foo", b"[camera]\n", "neither a scene file (.toml) nor a model"),
    ("empty.obj", b"", "the file is empty"),
    ("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"),
    ("corrupt.glb", bytes(range(256)) * 4, "cannot read mesh"),
    ("nan.off", b"OFF\n3 1 0\n0 0 0\nnan 1 0\n0 0 1\n3 0 1 2\n", "NaN or Inf"),
    ("missing.stl", None, "not found"),
])
def test_bad_models_are_one_line_errors(tmp_path, capsys, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    out = tmp_path / "x.png"
    assert main(["render", str(path), "-o", str(out), "--save-scene", str(tmp_path / "s.toml"), *SMALL]) == 1
    err = capsys.readouterr().err
    assert message in err and err.startswith("fsgl: ") and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ([name] if content is not None else [])


def test_no_ground_with_a_scene_file_is_an_error(capsys):
    assert main(["render", str(ROOT / "assets" / "scenes" / "default.toml"), "--no-ground", *SMALL]) == 1
    assert "--no-ground" in capsys.readouterr().err


# -- --save-scene --------------------------------------------------------------------------------

@pytest.mark.parametrize("up", ["+y", "+z"])
@pytest.mark.parametrize("model", ["box.obj", "two.glb"])
def test_saved_scene_renders_the_same_image(tmp_path, capsys, model, up):
    path = (two_mesh_gltf(tmp_path) if model == "two.glb"
            else model_file(tmp_path, trimesh.creation.box(extents=(2.0, 1.0, 0.5)), ".obj"))
    saved, first, second = tmp_path / "out" / "scene.toml", tmp_path / "a.exr", tmp_path / "b.exr"
    saved.parent.mkdir()
    assert main(["render", str(path), "-o", str(first), "--save-scene", str(saved), "--up", up, *SMALL]) == 0
    assert main(["render", str(saved), "-o", str(second), "--spp", "4", "--quiet"]) == 0
    np.testing.assert_array_equal(read_image(first), read_image(second))
    written = sorted(p.name for p in saved.parent.iterdir())
    # A mesh the file holds whole is referred to; the glTF's nodes are written beside.
    assert written == (["scene.blue.ply", "scene.red.ply", "scene.toml"] if model == "two.glb" else ["scene.toml"])
    loaded = fsgl.load_scene(saved)
    assert loaded.camera == load_scene(path, width=48, height=36, up=up).camera
    assert [o.name for o in loaded.objects][-1] == "ground"
    if model == "box.obj":  # the file and the turn, exactly: a quarter turn about x for +z
        assert ("rotate_deg = [-90.0, 0.0, 0.0]" in saved.read_text()) == (up == "+z")
        np.testing.assert_array_equal(loaded.objects[0].matrix, load_scene(path, up=up).objects[0].matrix)


def test_save_scene_of_a_scene_file_and_of_a_placed_mesh(tmp_path):
    """Any scene: objects with a rotation, a mirror and a shear (written placed), a constant sky."""
    shear = np.eye(4)
    shear[0, 1] = 0.5
    mirror = np.diag([-1.0, 2.0, 1.0, 1.0])
    mirror[:3, 3] = [0.5, 0.0, -1.0]
    box = fsgl.Scene.from_trimesh(trimesh.creation.box(), WHITE)
    objects = tuple(fsgl.SceneObject(box.objects[0].mesh, matrix, (0.2, 0.4, 0.6), name=f"box {i}")
                    for i, matrix in enumerate([np.eye(4), shear, mirror]))
    scene = fsgl.Scene(box.camera, WHITE, objects)
    files = save_scene(scene, tmp_path / "s.toml")
    assert [f.name for f in files] == ["s.box_0.ply", "s.box_1.ply", "s.box_2.ply", "s.toml"]
    loaded = fsgl.load_scene(tmp_path / "s.toml")
    assert loaded.camera == scene.camera and loaded.environment == scene.environment
    for before, after in zip(scene.objects, loaded.objects):
        a, b = before.world_mesh(), after.world_mesh()
        np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-6)
        np.testing.assert_allclose(a.normals, b.normals, atol=1e-6)
        np.testing.assert_array_equal(a.faces, b.faces)
        assert after.albedo == before.albedo and after.name == before.name
    with pytest.raises(FsglError, match="saved as .toml"):
        save_scene(scene, tmp_path / "s.json")


# -- the three commands ---------------------------------------------------------------------------

def test_compare_takes_a_model(tmp_path):
    pytest.importorskip("flip_evaluator")
    path = model_file(tmp_path, trimesh.creation.box(), ".ply")
    out = tmp_path / "cmp"
    assert main(["compare", str(path), "--samplers", "brdf", "--env", str(ROOT / "assets" / "env" / "overcast.exr"),
                 "--spp", "2", "--reference-spp", "4", "--width", "24", "--height", "18", "--out-dir", str(out),
                 "--quiet", "--save-scene", str(tmp_path / "s.toml")]) == 0
    assert (out / "compare.json").is_file()
    saved = fsgl.load_scene(tmp_path / "s.toml")
    assert saved.camera == load_scene(path, width=24, height=18).camera
    # The model's map at scale 1, as `fsgl render --env` gives it: the first row's scene.
    assert saved.environment == Environment(path=ROOT / "assets" / "env" / "overcast.exr")


def test_view_takes_a_model(xdisplay, tmp_path, gl_ctx):
    """`fsgl view MODEL`: its screenshot is the offscreen render of the model's scene."""
    path = model_file(tmp_path, trimesh.creation.box(), ".obj")
    result, shots = fsgl_view(xdisplay, tmp_path, "wait-frames 1\nscreenshot\nkey Q\n", str(path),
                              "--sampler", "brdf", "--spp", "4")
    assert result.returncode == 0, result.stderr
    expected = load_scene(path, width=64, height=48)
    shot_camera = shots[0]["camera"]
    assert tuple(shot_camera["eye"]) == pytest.approx(expected.camera.eye)
    image = fsgl.render(expected, "brdf", spp=4, ctx=gl_ctx)
    np.testing.assert_array_equal(read_image(tmp_path / shots[0]["exr"]), image)


# -- the top-level API ---------------------------------------------------------------------------

def test_import_fsgl_is_cheap_and_the_api_is_at_the_top():
    code = ("import sys, fsgl; heavy = [m for m in ('trimesh', 'moderngl', 'fsgl.renderer') if m in sys.modules]; "
            "print(heavy); import fsgl.renderer, fsgl.scene, fsgl.model; "
            "print(fsgl.Renderer is fsgl.renderer.Renderer, fsgl.render is fsgl.renderer.render, "
            "fsgl.Scene is fsgl.scene.Scene, fsgl.load_scene is fsgl.model.load_scene)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                            cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert result.stdout.splitlines() == ["[]", "True True True True"], result.stderr
    assert set(fsgl.__all__) <= set(dir(fsgl))
    with pytest.raises(AttributeError, match="no_such_name"):
        fsgl.no_such_name  # noqa: B018


def test_load_scene_takes_a_toml_a_dict_and_a_model(tmp_path, gl_ctx):
    path = model_file(tmp_path, trimesh.creation.box(), ".off")
    from_dict = fsgl.load_scene({"environment": {"constant": [1, 1, 1]}, "object": [{"mesh": str(path)}]})
    from_model = fsgl.load_scene(path)
    assert fsgl.scene_from_model(path).camera == from_model.camera
    np.testing.assert_array_equal(from_dict.objects[0].mesh.vertices, from_model.objects[0].mesh.vertices)
    assert fsgl.load_scene(ROOT / "assets" / "scenes" / "default.toml").objects[0].name == "ground"
    renderer = fsgl.Renderer(fsgl.load_scene(path, width=16, height=12), gl_ctx)
    try:
        assert renderer.render("brdf", 2).shape == (12, 16, 3)
    finally:
        renderer.release()


def test_version_from_metadata_or_pyproject(monkeypatch):
    from importlib import metadata

    from fsgl.scene import read_toml
    declared = read_toml(ROOT / "pyproject.toml", "pyproject.toml")["project"]["version"]
    assert fsgl.__version__ == declared
    result = subprocess.run([sys.executable, "-m", "fsgl", "--version"], capture_output=True, text=True,
                            timeout=120, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert result.stdout == f"fsgl {declared}\n" and result.returncode == 0

    def not_installed(name):
        raise metadata.PackageNotFoundError(name)
    monkeypatch.setattr(metadata, "version", not_installed)
    assert fsgl._version() == declared  # a source checkout that is not installed


def test_short_out_option():
    args = build_parser().parse_args(["render", "m.obj", "-o", "a.png", "-o", "b.exr"])
    assert args.out == [Path("a.png"), Path("b.exr")] and args.scene == Path("m.obj")


def test_docs_list_the_model_suffixes():
    page = (ROOT / "docs" / "guide" / "models.md").read_text()
    assert all(f"`{suffix}`" in page for suffix in MODEL_SUFFIXES)
