"""`fsgl render` and `fsgl export` as a user runs them: outputs, exit codes, one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fsgl.cli import build_parser, main
from fsgl.defaults import (COMPARE_REFERENCE_SPP, DEFAULT_GRID, DEFAULT_SAMPLER, DEFAULT_SEED, DEFAULT_SPP,
                           DEFAULT_VISIBILITY)
from fsgl.image_io import read_image

SMALL = ["--width", "40", "--height", "30", "--quiet"]


def run_cli(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fsgl", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, cwd=cwd, timeout=300)


def test_render_writes_exr_and_png(tmp_path, capsys):
    exr, png = tmp_path / "x.exr", tmp_path / "x.png"
    assert main(["render", *SMALL, "--spp", "4", "--out", str(exr), "--out", str(png)]) == 0
    hdr, ldr = read_image(exr), read_image(png)
    assert hdr.shape == (30, 40, 3) and ldr.shape == (30, 40, 3)
    assert np.isfinite(hdr).all() and hdr.max() > 0
    # PNG = sRGB(exposure 0) of the EXR, 8 bit.
    from fsgl.image_io import tonemap
    np.testing.assert_allclose(ldr * 255.0, tonemap(hdr), atol=0.51)
    assert list(tmp_path.iterdir()) == sorted(tmp_path.iterdir()) and len(list(tmp_path.iterdir())) == 2


def test_render_without_arguments_writes_fsgl_png(tmp_path):
    result = run_cli("--width", "32", "--height", "24", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "fsgl.png").is_file()


@pytest.mark.parametrize("mode, option", [("voxel", ["--voxel-resolution", "64"]),
                                          ("cube", ["--cube-face-size", "32"])])
def test_visibility_modes_and_their_options(tmp_path, capsys, mode, option):
    """A fast mode with its option renders the scene the option's way: not as `exact`,
    and not as the mode's default."""
    def render(name: str, *args: str) -> np.ndarray:
        assert main(["render", *SMALL, "--spp", "4", "--out", str(tmp_path / f"{name}.exr"), *args]) == 0
        return read_image(tmp_path / f"{name}.exr")
    exact, default, optioned = render("e"), render("d", "--visibility", mode), render("o", "--visibility", mode, *option)
    assert f"{mode} visibility" in capsys.readouterr().out
    assert not np.array_equal(exact, default) and not np.array_equal(default, optioned)


def test_same_seed_same_bits(tmp_path):
    for name in ("a", "b"):
        assert main(["render", *SMALL, "--spp", "3", "--seed", "7", "--out", str(tmp_path / f"{name}.exr"),
                     "--out", str(tmp_path / f"{name}.png")]) == 0
    assert (tmp_path / "a.exr").read_bytes() == (tmp_path / "b.exr").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


@pytest.mark.parametrize("args, message", [
    (["render", "--sampler", "nope"], "invalid choice: 'nope'"),
    (["render", "--spp", "0"], "must be at least 1"),
    (["render", "--grid", "16by64"], "expected R1xR2"),
    (["render", "--grid", "1x1"], "at least 2 cells"),
    (["render", "--grid", "128x128"], "at most 8192"),
    (["render", "--exposure", "abc"], "expected a number"),
    (["render", "--out", "/no/such/folder/x.png"], "does not exist"),
    (["render", "--out", "x.tiff"], "unknown output format"),
    (["render", "/no/such/scene.toml"], "scene file not found"),
    (["render", "--env", "/no/such/map.exr"], "image file not found"),
    (["render", "--visibility", "rays"], "invalid choice: 'rays'"),
    (["render", "--up", "sideways"], "unknown up axis 'sideways': expected one of +y, -y, +z, -z, +x, -x"),
    (["render", "--up", "+z"], "is for a model file"),  # the default scene is a scene file
    (["render", "--visibility", "voxel", "--voxel-resolution", "5000"], "voxel resolution must be a whole number"),
    (["render", "--visibility", "cube", "--cube-face-size", "4"], "cube face size must be a whole number"),
])
def test_bad_options_give_one_line_and_nonzero_exit(tmp_path, args, message):
    result = run_cli(*args, *SMALL, cwd=tmp_path)
    assert result.returncode != 0
    assert message in result.stderr
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("fsgl: ")
    assert "Traceback" not in result.stderr
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_no_gl_driver_names_the_debian_packages(tmp_path):
    # glvnd finds no EGL vendor library: the same as a machine without Mesa's EGL. `--gl egl`:
    # without it, OSMesa stands in (tests/test_headless.py).
    result = run_cli("render", *SMALL, "--gl", "egl",
                     env={"__EGL_VENDOR_LIBRARY_FILENAMES": str(tmp_path / "none.json")}, cwd=tmp_path)
    assert result.returncode == 1
    assert "no usable OpenGL" in result.stderr and "libegl-mesa0" in result.stderr
    assert result.stderr.count("\n") == 1


def test_export_mitsuba_writes_a_loadable_scene(tmp_path):
    from fsgl.resources import DEFAULT_SCENE
    out = tmp_path / "scene.xml"
    assert main(["export", "mitsuba", str(DEFAULT_SCENE), str(out), "--spp", "4"]) == 0
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    loaded = mi.load_file(str(out))
    assert len(loaded.shapes()) == 4


def test_export_mitsuba_up_turns_a_model_and_no_ground_drops_the_ground(tmp_path, capsys):
    from fsgl.mesh import load_mesh
    from fsgl.model import load_scene
    from fsgl.resources import ASSETS_DIR
    model = ASSETS_DIR / "meshes" / "torus_knot.ply"
    for name, options in (("plain", []), ("turned", ["--up", "+z"]), ("bare", ["--up", "+z", "--no-ground"])):
        assert main(["export", "mitsuba", str(model), str(tmp_path / f"{name}.xml"), "--spp", "4", *options]) == 0
    capsys.readouterr()
    turned = load_scene(model, up="+z")
    written = load_mesh(tmp_path / "turned_files" / "object00_torus_knot.ply")
    np.testing.assert_allclose(written.vertices, turned.objects[0].world_mesh().vertices, atol=1e-6)
    plain = load_mesh(tmp_path / "plain_files" / "object00_torus_knot.ply")
    assert np.abs(plain.vertices - written.vertices).max() > 0.1  # --up was not ignored
    assert sorted(p.name for p in (tmp_path / "turned_files").glob("*.ply")) == ["object00_torus_knot.ply",
                                                                                 "object01_ground.ply"]
    assert [p.name for p in (tmp_path / "bare_files").glob("*.ply")] == ["object00_torus_knot.ply"]
    assert "ground" not in (tmp_path / "bare.xml").read_text()
    with pytest.raises(SystemExit) as info:  # the render command's parser: the same one-line error
        main(["export", "mitsuba", str(model), str(tmp_path / "x.xml"), "--up", "z"])
    assert info.value.code == 2 and "unknown up axis 'z'" in capsys.readouterr().err
    assert not (tmp_path / "x.xml").exists()


def test_render_view_and_compare_share_the_defaults():
    """No options: the same sampler, M, grid, seed and visibility as fsgl/defaults.py, and
    the same as the API each command calls."""
    import dataclasses
    import inspect

    from fsgl.compare import compare
    from fsgl.sampling import get_sampler
    from fsgl.viewer import ViewerOptions

    parser = build_parser()
    render, view, comparison = (parser.parse_args([command]) for command in ("render", "view", "compare"))
    for args in (render, view, comparison):
        assert (args.grid, args.seed, args.visibility) == (DEFAULT_GRID, DEFAULT_SEED, DEFAULT_VISIBILITY)
    assert render.sampler == view.sampler == DEFAULT_SAMPLER
    assert render.spp is None and get_sampler(DEFAULT_SAMPLER).default_spp == DEFAULT_SPP  # the sampler's M
    assert view.spp == comparison.spp == DEFAULT_SPP
    assert comparison.reference_spp == COMPARE_REFERENCE_SPP
    viewer_defaults = {f.name: f.default for f in dataclasses.fields(ViewerOptions)
                       if f.default is not dataclasses.MISSING}
    for name in ("sampler", "split_sampler", "split", "spp", "grid", "seed", "visibility", "exposure",
                 "scale", "max_frames", "screenshot_dir", "inline"):
        assert getattr(view, name) == viewer_defaults[name], name
    api = inspect.signature(compare).parameters
    for name in ("spp", "grid", "reference_spp", "seed", "visibility"):
        assert getattr(comparison, name) == api[name].default, name


@pytest.mark.parametrize("command", [[], ["render"], ["view"], ["export"], ["compare"], ["info"], ["batch"]])
def test_help_ends_with_examples(command, capsys):
    """`fsgl --help` and each command's --help end with two or three examples of it."""
    with pytest.raises(SystemExit):
        build_parser().parse_args([*command, "--help"])
    text = capsys.readouterr().out
    assert "\nexamples:\n" in text
    examples = [line for line in text.split("\nexamples:\n", 1)[1].splitlines() if line.startswith("  ")]
    name = command[0] if command else "render"
    assert 2 <= len(examples) <= 3 and all(f"fsgl {name}" in line for line in examples), examples
