"""AOVs (fsgl/aovs.py): depth against Mitsuba 3's depth AOV, normals, positions, object ids,
coverage against a square's exact area, point AOVs at the pixel centre and box AOVs over
the colour's positions, the EXR channels, and the CLI's and batch's handling. 48x36 images."""

from __future__ import annotations

import json
import math

import numpy as np
import OpenImageIO as oiio
import pytest

import fsgl
from fsgl.aovs import AOVS, BACKGROUND_OBJECT, check_aovs, exr_channels
from fsgl.batch import load_spec, run_batch
from fsgl.cli import main
from fsgl.errors import FsglError
from fsgl.image_io import write_image
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Scene, load_scene

W, H = 48, 36
SPHERE = 2                    # assets/scenes/default.toml: ground, knot, sphere, box
SPHERE_CENTRE, SPHERE_RADIUS = np.array([0.5, 0.35, -0.3]), 0.35
MITSUBA_NEAR_CLIP = 0.01      # Mitsuba's rays start on the near plane, so its t is short by near/cos
# fsgl interpolates the view depth per vertex in float32, Mitsuba intersects in float32:
# both at the same pixel centres, they agree to float rounding (measured: 1.1e-6 relative).
MAX_DEPTH_RELATIVE = 1e-5


@pytest.fixture(scope="module")
def scene() -> Scene:
    return load_scene(DEFAULT_SCENE).with_overrides(width=W, height=H)


@pytest.fixture(scope="module")
def aovs(gl_ctx, scene) -> dict[str, np.ndarray]:
    renderer = Renderer(scene, gl_ctx)
    try:
        return renderer.aovs(list(AOVS))
    finally:
        renderer.release()


def eroded(objects: np.ndarray) -> np.ndarray:
    """Pixels whose 3x3 neighbourhood is all the same object: away from every silhouette."""
    padded = np.pad(objects, 1, constant_values=BACKGROUND_OBJECT)
    keep = objects != BACKGROUND_OBJECT
    for dy in range(3):
        for dx in range(3):
            keep &= padded[dy:dy + objects.shape[0], dx:dx + objects.shape[1]] == objects
    return keep


def test_arrays_have_the_documented_shapes_and_types(aovs):
    assert aovs["depth"].shape == aovs["object"].shape == (H, W)
    for name in ("normal", "albedo", "position"):
        assert aovs[name].shape == (H, W, 3) and aovs[name].dtype == np.float32
    assert aovs["depth"].dtype == np.float32 and aovs["object"].dtype == np.int32
    assert aovs["coverage"].shape == (H, W) and aovs["coverage"].dtype == np.float32
    background = aovs["object"] == BACKGROUND_OBJECT
    assert background[0].all() and not background[-1].any()  # sky at the top, ground at the bottom
    for name in ("depth", "normal", "albedo", "position", "coverage"):
        assert not aovs[name][background].any(), name
    np.testing.assert_array_equal(aovs["coverage"][~background], 1.0)  # one position, the centre


def test_depth_agrees_with_mitsubas_depth_aov_on_interior_pixels(scene, aovs):
    """Mitsuba's `aov` integrator (dd.y:depth) gives the ray distance t; times the cosine to
    the view axis, plus the near plane its rays start on, it is the view depth. A stratified
    sampler with one unjittered sample puts Mitsuba's ray through the pixel centre, as fsgl's."""
    mi = pytest.importorskip("mitsuba")
    from fsgl.export.mitsuba import mitsuba_scene_dict

    mi.set_variant("scalar_rgb")
    description = mitsuba_scene_dict(scene, 1)
    description["integrator"] = {"type": "aov", "aovs": "dd.y:depth"}
    description["sensor"]["sampler"] = {"type": "stratified", "sample_count": 1, "jitter": False}
    description["sensor"]["near_clip"] = MITSUBA_NEAR_CLIP
    t = np.array(mi.render(mi.load_dict(description), seed=0), dtype=np.float64)[..., 0]
    cosine = scene.camera.ray_directions() @ scene.camera.basis()[2]
    theirs = t * cosine + MITSUBA_NEAR_CLIP
    interior = eroded(aovs["object"])
    relative = np.abs(aovs["depth"] - theirs)[interior] / theirs[interior]
    assert interior.sum() > 1000
    assert relative.max() <= MAX_DEPTH_RELATIVE, f"max relative difference {relative.max():.2e}"
    assert not t[aovs["object"] == BACKGROUND_OBJECT].any()  # Mitsuba's background depth is 0 too


def test_normals_are_unit_face_the_camera_and_match_the_sphere(scene, aovs):
    covered = aovs["object"] != BACKGROUND_OBJECT
    normal, position = aovs["normal"][covered], aovs["position"][covered]
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-5)
    assert ((np.asarray(scene.camera.eye) - position) * normal).sum(axis=1).min() > 0
    sphere = eroded(aovs["object"]) & (aovs["object"] == SPHERE)
    analytic = aovs["position"][sphere] - SPHERE_CENTRE
    analytic /= np.linalg.norm(analytic, axis=1, keepdims=True)
    assert sphere.sum() > 10
    # Interpolated vertex normals of a tessellated sphere: within a degree of the true one.
    assert (analytic * aovs["normal"][sphere]).sum(axis=1).min() > np.cos(np.radians(1.0))


def test_positions_reproject_to_their_pixel_centres_and_give_the_depth(scene, aovs):
    camera = scene.camera
    covered = aovs["object"] != BACKGROUND_OBJECT
    rows, columns = np.nonzero(covered)
    p = np.c_[aovs["position"][covered], np.ones(covered.sum())] @ camera.view_matrix().T
    clip = p @ camera.projection_matrix(0.1, 100.0).T
    x = (clip[:, 0] / clip[:, 3] + 1) / 2 * W
    y = (1 - clip[:, 1] / clip[:, 3]) / 2 * H
    np.testing.assert_allclose(x, columns + 0.5, atol=2e-3)
    np.testing.assert_allclose(y, rows + 0.5, atol=2e-3)
    np.testing.assert_allclose(-p[:, 2], aovs["depth"][covered], rtol=1e-5)


def test_object_ids_are_the_nearest_objects_index_and_albedo_its_albedo(gl_ctx, scene, aovs):
    """Each object alone gives its own depth; the id must be the nearest one's (ties, where
    two objects touch, left out), -1 where none covers the pixel."""
    depths = []
    for obj in scene.objects:
        renderer = Renderer(Scene(scene.camera, scene.environment, (obj,)), gl_ctx)
        depth = renderer.aovs("depth")["depth"]
        renderer.release()
        depths.append(np.where(depth > 0, depth, np.inf))
    depths = np.array(depths)
    nearest = np.where(np.isfinite(depths.min(axis=0)), depths.argmin(axis=0), BACKGROUND_OBJECT)
    ordered = np.sort(depths, axis=0)
    with np.errstate(invalid="ignore"):  # inf - inf where no object covers the pixel
        clear = ~(ordered[1] - ordered[0] <= 1e-3 * ordered[0])
    assert clear.sum() > 0.95 * W * H
    np.testing.assert_array_equal(aovs["object"][clear], nearest[clear])
    assert set(np.unique(aovs["object"])) == {BACKGROUND_OBJECT, *range(len(scene.objects))}
    covered = aovs["object"] != BACKGROUND_OBJECT
    albedos = np.array([obj.albedo for obj in scene.objects], np.float32)
    np.testing.assert_allclose(aovs["albedo"][covered], albedos[aovs["object"][covered]], atol=1e-6)


POINT_AOVS = [name for name, aov in AOVS.items() if aov.point]
BOX_AOVS = [name for name, aov in AOVS.items() if not aov.point]


def test_point_and_box_aovs_are_those_documented():
    assert POINT_AOVS == ["depth", "normal", "position", "object"]
    assert BOX_AOVS == ["albedo", "coverage"]


def test_box_aovs_average_the_jitters_and_point_aovs_are_the_centres(gl_ctx, scene):
    renderer = Renderer(scene, gl_ctx)
    jitters = [(0.25, -0.125), (-0.375, 0.25)]
    each = [renderer.aovs(BOX_AOVS, jitters=[j]) for j in jitters]
    both = renderer.aovs(list(AOVS), jitters=jitters)  # the centre is not among them
    centre = renderer.aovs(list(AOVS))
    renderer.release()
    for name in BOX_AOVS:
        np.testing.assert_allclose(both[name], (each[0][name] + each[1][name]) / 2, rtol=1e-6, atol=1e-7)
    for name in POINT_AOVS:
        np.testing.assert_array_equal(both[name], centre[name])
    assert (each[0]["albedo"] != each[1]["albedo"]).any()  # the jitters did move the silhouettes
    # A point AOV at another point: what that position sees.
    at_first = renderer_aovs(gl_ctx, scene, POINT_AOVS, point=jitters[0])
    for name in POINT_AOVS:
        np.testing.assert_array_equal(at_first[name], renderer_aovs(gl_ctx, scene, POINT_AOVS, jitters=[jitters[0]],
                                                                   point=jitters[0])[name])
    assert (at_first["object"] != centre["object"]).any()


def renderer_aovs(gl_ctx, scene: Scene, names, **options) -> dict[str, np.ndarray]:
    renderer = Renderer(scene, gl_ctx)
    try:
        return renderer.aovs(names, **options)
    finally:
        renderer.release()


@pytest.mark.parametrize("options", [{"aa": 4}, {"aa": 1, "pixel_filter": "box"}, {"aa": 4, "frame": 2}],
                         ids=["aa4", "box-filter", "aa4-frame2"])
def test_a_renders_point_aovs_are_its_pixel_centres_and_box_aovs_its_positions(gl_ctx, scene, options):
    renderer = Renderer(scene, gl_ctx)
    sampler, spp = ("reference", 64) if options.get("pixel_filter") else ("brdf", 4)
    _, aovs = renderer.render_with_aovs(list(AOVS), sampler, spp, **options)
    centre = renderer.aovs(POINT_AOVS)
    from fsgl.pass_plan import PassPlan
    from fsgl.renderer import settings_of
    positions = PassPlan.of(settings_of(sampler, spp, options)).positions()
    assert (0.0, 0.0) not in positions or not options.get("pixel_filter")
    box = renderer.aovs(BOX_AOVS, jitters=positions)
    renderer.release()
    for name in POINT_AOVS:
        np.testing.assert_array_equal(aovs[name], centre[name], err_msg=name)
    for name in BOX_AOVS:
        np.testing.assert_allclose(aovs[name], box[name], rtol=1e-6, atol=1e-7, err_msg=name)


@pytest.mark.parametrize("against", ["sky", "ground"])
def test_an_anti_aliased_depth_is_a_surfaces_at_silhouettes(gl_ctx, scene, against):
    """No flying pixels: where the N positions see different depths (a sphere's silhouette
    against the sky, the default scene's objects against the ground behind them), the
    pixel's depth is one of them."""
    import trimesh

    from conftest import flat_shaded
    from fsgl.pass_plan import aa_positions
    from test_gl_render import furnace_scene

    if against == "sky":
        scene = furnace_scene(flat_shaded(trimesh.creation.icosphere(subdivisions=2)))
    renderer = Renderer(scene, gl_ctx)
    _, aovs = renderer.render_with_aovs(["depth"], "brdf", 4, aa=4)
    seen = np.stack([renderer.aovs(["depth"], point=p)["depth"] for p in aa_positions(4)])
    renderer.release()
    differ = (seen.max(axis=0) - seen.min(axis=0)) > 0.05 * seen.max(axis=0)
    silhouettes = differ & ((seen.min(axis=0) == 0.0) if against == "sky" else (seen.min(axis=0) > 0.0))
    assert silhouettes.sum() > 20
    assert np.all(np.any(aovs["depth"][None] == seen, axis=0))
    assert np.all(aovs["depth"][silhouettes] == seen[0][silhouettes])  # the centre's


def test_coverage_of_a_square_seen_head_on_is_its_area_in_each_pixel(gl_ctx):
    """`A` against the exact area of a square's image in each pixel: within 1/N for the N = 4
    positions of `--aa 4`, 0 and 1 exactly away from its edges."""
    from fsgl.mesh import Mesh
    from fsgl.scene import Camera, Environment, SceneObject

    w, h, distance = 32, 24, 3.0
    x0, x1, y0, y1 = -0.53, 0.61, -0.37, 0.44
    quad = Mesh.create(np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float),
                       np.array([[0, 1, 2], [0, 2, 3]]), source="square")
    camera = Camera(eye=(0.0, 0.0, distance), target=(0.0, 0.0, 0.0), fov_y=40.0, width=w, height=h)
    renderer = Renderer(Scene(camera, Environment(constant=(1.0, 1.0, 1.0)), (SceneObject(quad, name="square"),)),
                        gl_ctx)
    _, aovs = renderer.render_with_aovs(["coverage"], "brdf", 4, aa=4)
    renderer.release()
    half_height = math.tan(math.radians(camera.fov_y) / 2) * distance
    half_width = half_height * w / h
    u0, u1 = ((np.array([x0, x1]) / half_width + 1) * w / 2)          # image columns, from the left
    v0, v1 = ((1 - np.array([y1, y0]) / half_height) * h / 2)         # image rows, from the top
    cols, rows = np.arange(w), np.arange(h)
    overlap_x = np.clip(np.minimum(cols + 1, u1) - np.maximum(cols, u0), 0, 1)
    overlap_y = np.clip(np.minimum(rows + 1, v1) - np.maximum(rows, v0), 0, 1)
    exact = overlap_y[:, None] * overlap_x[None, :]
    assert ((exact > 0) & (exact < 1)).sum() > 40
    assert np.abs(aovs["coverage"] - exact).max() <= 1 / 4 + 1e-6
    np.testing.assert_array_equal(aovs["coverage"][exact == 1.0], 1.0)
    np.testing.assert_array_equal(aovs["coverage"][exact == 0.0], 0.0)


def test_render_returns_the_image_and_the_aovs(gl_ctx, scene):
    image = fsgl.render(scene, "brdf", 1, ctx=gl_ctx)
    same, aovs = fsgl.render(scene, "brdf", 1, ctx=gl_ctx, aovs="depth,object")
    np.testing.assert_array_equal(same, image)  # asking for AOVs leaves the colour alone
    assert list(aovs) == ["depth", "object"]


def test_unknown_names_are_one_line_errors():
    with pytest.raises(FsglError, match=r"^unknown AOV 'zdepth'; choose from depth, normal, albedo, "
                                        r"position, object, coverage$"):
        check_aovs(["depth", "zdepth"])
    assert check_aovs("object, depth,object") == ("object", "depth")


def test_the_exr_holds_the_named_channels_and_reads_back(tmp_path, aovs):
    image = np.random.default_rng(0).random((H, W, 3), np.float32)
    path = tmp_path / "out.exr"
    write_image(path, image, channels=exr_channels(aovs))
    read = oiio.ImageBuf(str(path))
    names = list(read.spec().channelnames)
    assert sorted(names) == sorted(["R", "G", "B", "Z", "N.X", "N.Y", "N.Z", "albedo.R", "albedo.G",
                                    "albedo.B", "P.X", "P.Y", "P.Z", "object.id", "A"])
    pixels = read.get_pixels(oiio.FLOAT)
    channel = {name: pixels[..., k] for k, name in enumerate(names)}
    np.testing.assert_array_equal(np.dstack([channel[c] for c in "RGB"]), image)
    np.testing.assert_array_equal(channel["Z"], aovs["depth"])
    np.testing.assert_array_equal(np.dstack([channel[f"N.{a}"] for a in "XYZ"]), aovs["normal"])
    np.testing.assert_array_equal(np.dstack([channel[f"P.{a}"] for a in "XYZ"]), aovs["position"])
    np.testing.assert_array_equal(channel["object.id"].astype(np.int32), aovs["object"])
    np.testing.assert_array_equal(channel["A"], aovs["coverage"])


def test_png_with_aovs_is_refused_before_rendering(tmp_path, aovs, capsys):
    with pytest.raises(FsglError, match="AOVs are written only into EXR files"):
        write_image(tmp_path / "out.png", np.zeros((H, W, 3), np.float32), channels=exr_channels(aovs))
    assert main(["render", "--aov", "depth", "-o", str(tmp_path / "a.exr"), "-o", str(tmp_path / "a.png")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a.png: AOVs are written only into EXR files" in err
    assert not list(tmp_path.iterdir())


def test_cli_unknown_aov_is_a_one_line_error_and_known_ones_are_written(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["render", "--aov", "depth,mask", "-o", str(tmp_path / "a.exr")])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1
    assert "unknown AOV 'mask'; choose from depth, normal, albedo, position, object" in err
    out = tmp_path / "a.exr"
    assert main(["render", "--aov", "object,depth", "-o", str(out), "--width", "16", "--height", "12",
                 "--sampler", "brdf", "--spp", "1", "--quiet"]) == 0
    assert set(oiio.ImageInput.open(str(out)).spec().channelnames) == {"R", "G", "B", "Z", "object.id"}


def test_batch_writes_the_aov_channels_and_checks_the_names(tmp_path):
    spec = tmp_path / "spec.toml"
    lines = ["[batch]", f"scenes = [{json.dumps(str(DEFAULT_SCENE))}]", "width = 16", "height = 12",
             'samplers = ["brdf"]', "spp = 1", 'aovs = ["depth", "normal"]']
    spec.write_text("\n".join(lines) + "\n")
    (job,) = load_spec(spec).jobs
    assert job.aovs == ("depth", "normal") and job.settings()["aovs"] == ["depth", "normal"]
    assert "aovs" not in load_spec({"batch": {"scenes": [str(DEFAULT_SCENE)]}}).jobs[0].settings()
    summary = run_batch(spec, tmp_path / "out", workers=1)
    assert summary.rendered == 1 and not summary.failed
    names = oiio.ImageInput.open(str(tmp_path / "out" / f"{job.id}.exr")).spec().channelnames
    assert set(names) == {"R", "G", "B", "Z", "N.X", "N.Y", "N.Z"}
    with pytest.raises(FsglError, match=r"job 1: aovs: unknown AOV 'alpha'"):
        load_spec({"job": [{"scene": str(DEFAULT_SCENE), "aovs": ["alpha"]}]})
    with pytest.raises(FsglError, match=r"\[batch\] aovs: expected a list of AOV names"):
        load_spec({"batch": {"scenes": [str(DEFAULT_SCENE)], "aovs": "depth"}})
