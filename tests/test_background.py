"""A transparent background: RGBA with premultiplied colour and alpha = the covered fraction
of a pixel's positions; neither the sky nor backdrops (a model's ground) drawn, and the
backdrops' shadows kept."""

from __future__ import annotations

import math

import numpy as np
import OpenImageIO as oiio
import pytest
from PIL import Image

from fsgl.batch import load_spec, run_batch
from fsgl.cli import main
from fsgl.errors import FsglError
from fsgl.image_io import tonemap, write_image
from fsgl.mesh import Mesh
from fsgl.model import load_scene
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.scene import Camera, Environment, Scene, SceneObject
from fsgl.scene_writer import save_scene
from fsgl.settings import RenderSettings

KNOT = ASSETS_DIR / "meshes" / "torus_knot.ply"


def test_alpha_is_the_covered_fraction_and_the_colour_premultiplied_in_a_furnace(gl_ctx):
    """A white-furnace square seen head-on: radiance = albedo exactly where covered, so the
    premultiplied colour is albedo x alpha at every pixel, and alpha the coverage AOV's
    fraction of the same positions (within 1/N of the square's exact area)."""
    w, h, distance, albedo = 32, 24, 3.0, 0.8
    x0, x1, y0, y1 = -0.53, 0.61, -0.37, 0.44
    quad = Mesh.create(np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float),
                       np.array([[0, 1, 2], [0, 2, 3]]), source="square")
    camera = Camera(eye=(0.0, 0.0, distance), target=(0.0, 0.0, 0.0), fov_y=40.0, width=w, height=h)
    scene = Scene(camera, Environment(constant=(1.0, 1.0, 1.0)), (SceneObject(quad, albedo=(albedo,) * 3),))
    renderer = Renderer(scene, gl_ctx)
    image, aovs = renderer.render_with_aovs(["coverage"], "brdf", 4, aa=4, background="transparent")
    opaque = renderer.render("brdf", 4, aa=4)
    renderer.release()
    assert image.shape == (h, w, 4) and opaque.shape == (h, w, 3)
    alpha = image[..., 3]
    np.testing.assert_array_equal(alpha, aovs["coverage"])
    assert ((alpha > 0) & (alpha < 1)).sum() > 20
    np.testing.assert_allclose(image[..., :3], albedo * np.repeat(alpha[..., None], 3, axis=2), atol=1e-6)
    half_height = math.tan(math.radians(camera.fov_y) / 2) * distance
    u0, u1 = (np.array([x0, x1]) / (half_height * w / h) + 1) * w / 2
    v0, v1 = (1 - np.array([y1, y0]) / half_height) * h / 2
    overlap_x = np.clip(np.minimum(np.arange(w) + 1, u1) - np.maximum(np.arange(w), u0), 0, 1)
    overlap_y = np.clip(np.minimum(np.arange(h) + 1, v1) - np.maximum(np.arange(h), v0), 0, 1)
    assert np.abs(alpha - overlap_y[:, None] * overlap_x[None, :]).max() <= 1 / 4 + 1e-6
    covered = alpha == 1
    np.testing.assert_array_equal(image[covered][:, :3], opaque[covered])  # the same samples


def test_a_models_ground_is_not_drawn_and_still_casts_its_shadows(gl_ctx):
    scene = load_scene(KNOT, width=48, height=36)
    assert [obj.backdrop for obj in scene.objects] == [False, True]
    renderer = Renderer(scene, gl_ctx)
    transparent, aovs = renderer.render_with_aovs(["object"], "fs-product", 8, background="transparent")
    opaque, seen = renderer.render_with_aovs(["object"], "fs-product", 8)
    renderer.release()
    knot = aovs["object"] == 0
    np.testing.assert_array_equal(aovs["object"][~knot], -1)  # the ground is background now
    ground = seen["object"] == 1  # ... where the opaque render sees it
    assert ground.sum() > 500 and (transparent[ground][:, 3] == 0).mean() > 0.9
    assert np.all(transparent[transparent[..., 3] == 0] == 0)
    # Where every position sees the knot, the same samples and the same shadow rays: the
    # ground still blocks the light from below.
    inside = transparent[..., 3] == 1
    assert inside.sum() > 100
    np.testing.assert_array_equal(transparent[inside][:, :3], opaque[inside])


def test_png_holds_straight_alpha_and_exr_premultiplied(tmp_path):
    rng = np.random.default_rng(1)
    alpha = rng.choice([0.0, 0.25, 0.5, 1.0], size=(6, 8)).astype(np.float32)
    colour = rng.random((6, 8, 3), np.float32)
    rgba = np.dstack([colour * alpha[..., None], alpha])
    write_image(tmp_path / "a.png", rgba, exposure=0.5)
    write_image(tmp_path / "a.exr", rgba, channels={"A": np.zeros((6, 8), np.float32), "Z": alpha})
    png = np.asarray(Image.open(tmp_path / "a.png"))
    assert png.shape == (6, 8, 4)
    np.testing.assert_array_equal(png[..., 3], np.round(alpha * 255))
    shown = alpha > 0
    np.testing.assert_array_equal(png[..., :3][shown], tonemap(colour, 0.5)[shown])
    exr = oiio.ImageBuf(str(tmp_path / "a.exr"))
    assert exr.spec().channelnames == ("R", "G", "B", "A", "Z")  # the coverage AOV yields to alpha
    np.testing.assert_array_equal(exr.get_pixels(oiio.FLOAT)[..., :4], rgba)


def test_formats_without_alpha_are_refused_before_rendering(tmp_path, capsys):
    assert main(["render", "--background", "transparent", "-o", str(tmp_path / "x.hdr")]) == 1
    assert capsys.readouterr().err.strip().endswith("a transparent background needs an output with alpha; "
                                                    "use .exr or .png")
    with pytest.raises(FsglError, match="needs an output with alpha"):
        write_image(tmp_path / "x.jpg", np.zeros((2, 2, 4), np.float32))
    with pytest.raises(FsglError, match="unknown background 'clear'; choose environment or transparent"):
        RenderSettings(background="clear").checked()


def test_scene_files_mark_backdrops_and_save_scene_keeps_them(tmp_path):
    scene = load_scene(DEFAULT_SCENE)
    assert [obj.name for obj in scene.objects if obj.backdrop] == ["ground"]
    save_scene(scene, tmp_path / "saved.toml")
    assert [obj.backdrop for obj in load_scene(tmp_path / "saved.toml").objects] == [o.backdrop for o in scene.objects]


def test_batch_and_data_sets_take_the_background(tmp_path):
    spec = {"batch": {"scenes": [str(KNOT)], "background": ["environment", "transparent"], "spp": 2,
                      "width": 24, "height": 18, "png": True}}
    jobs = load_spec(spec).jobs
    assert [job.background for job in jobs] == ["environment", "transparent"] and "transparent" in jobs[1].id
    assert run_batch(spec, tmp_path / "batch", workers=1).rendered == 2
    assert oiio.ImageBuf(str(tmp_path / "batch" / f"{jobs[1].id}.exr")).spec().channelnames == ("R", "G", "B", "A")
    assert Image.open(tmp_path / "batch" / f"{jobs[0].id}.png").mode == "RGB"
    assert Image.open(tmp_path / "batch" / f"{jobs[1].id}.png").mode == "RGBA"
    dataset = {"dataset": {"scene": str(KNOT), "background": "transparent", "spp": 2, "width": 24, "height": 18,
                           "cameras": [{"kind": "orbit", "count": 2}]}}
    assert run_batch(dataset, tmp_path / "dataset", workers=1).rendered == 2
    assert Image.open(tmp_path / "dataset" / "orbit-001.png").mode == "RGBA"
