"""`fsgl view`: camera and state logic without a window, then scripted sessions in a real
glfw window under Xvfb: samplers switched, split view, orbit, resize, screenshots equal to
offscreen renders of the same camera and settings, window grabs upright, drags at the drag
scale, frames in flight cancelled by a change, fs accumulation approaching reference,
render errors shown without ending the viewer, clean exits, and the no-display message."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fsgl.defaults import DEFAULT_AA
from fsgl.errors import FsglError
from fsgl.image_io import read_image, tonemap
from fsgl.metrics import relative_mse
from fsgl.render_hooks import RenderHooks
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Camera, load_scene
from fsgl.viewer.keys import BINDINGS, binding_for, help_rows, parse_key
from fsgl.viewer.script import parse_script
from fsgl.viewer.state import MIN_POLAR_DEG, ZOOM_PER_STEP, Accumulation, OrbitCamera, ViewerState

XVFB = shutil.which("Xvfb") or ("/usr/bin/Xvfb" if os.path.exists("/usr/bin/Xvfb") else None)
HOME = Camera(eye=(0.0, 1.6, 3.6), target=(0.0, 0.35, 0.0), up=(0.0, 1.0, 0.0), fov_y=38.0, width=64, height=48)


# -- without a window ---------------------------------------------------------------------

def project(camera: Camera, point) -> np.ndarray:
    """Window pixel (x right, y down) of a world point."""
    p = camera.projection_matrix(0.1, 100.0) @ camera.view_matrix() @ np.append(point, 1.0)
    ndc = p[:3] / p[3]
    return np.array([(ndc[0] + 1) / 2 * camera.width, (1 - ndc[1]) / 2 * camera.height])


def test_untouched_and_reset_camera_is_the_scene_camera():
    orbit = OrbitCamera(HOME)
    assert orbit.camera(64, 48) == HOME
    assert orbit.camera(32, 20) == replace(HOME, width=32, height=20)
    orbit.orbit(13, -7, 48)
    orbit.pan(3, 4, 48)
    orbit.zoom(2)
    assert orbit.camera(64, 48) != HOME
    orbit.reset()
    assert orbit.camera(64, 48) == HOME


def test_orbit_turns_about_the_target_with_the_mouse():
    orbit = OrbitCamera(HOME)
    right, _, _ = HOME.basis()
    orbit.orbit(10, 0, 48)  # drag right: the eye turns to its left, same distance, same height
    cam = orbit.camera(64, 48)
    moved = np.subtract(cam.eye, HOME.eye)
    assert np.dot(moved, right) < 0 and abs(moved[1]) < 1e-12
    assert cam.target == HOME.target
    assert np.linalg.norm(np.subtract(cam.eye, cam.target)) == pytest.approx(orbit.distance)
    assert orbit.distance == pytest.approx(np.linalg.norm(np.subtract(HOME.eye, HOME.target)))
    # Half the window height of drag is 90 degrees: 10 px of 48 is 10/48 * 180 degrees.
    a, b = np.subtract(HOME.eye, HOME.target), np.subtract(cam.eye, cam.target)
    a[1] = b[1] = 0
    angle = math.degrees(math.acos(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b)))
    assert angle == pytest.approx(10 / 48 * 180)
    orbit.orbit(0, 5, 48)  # drag down: the eye rises
    assert orbit.camera(64, 48).eye[1] > cam.eye[1]
    orbit.orbit(0, 10_000, 48)  # clamped short of straight above the target
    offset = np.subtract(orbit.camera(64, 48).eye, HOME.target)
    polar = math.degrees(math.acos(offset[1] / np.linalg.norm(offset)))
    assert polar == pytest.approx(MIN_POLAR_DEG)
    orbit.orbit(0, -10_000, 48)
    offset = np.subtract(orbit.camera(64, 48).eye, HOME.target)
    assert math.degrees(math.acos(offset[1] / np.linalg.norm(offset))) == pytest.approx(180 - MIN_POLAR_DEG)


def test_pan_keeps_the_grabbed_point_under_the_cursor_and_zoom_dollies():
    orbit = OrbitCamera(HOME)
    orbit.pan(7, -5, 48)
    cam = orbit.camera(64, 48)
    centre = np.array([32.0, 24.0])
    # The old target, at the target's depth, moved on screen by the mouse delta.
    np.testing.assert_allclose(project(cam, HOME.target) - centre, [7, -5], atol=1e-9)
    np.testing.assert_allclose(np.subtract(cam.eye, cam.target), np.subtract(HOME.eye, HOME.target), atol=1e-12)
    before = orbit.distance
    orbit.zoom(3)
    assert orbit.distance == pytest.approx(before * ZOOM_PER_STEP ** 3)
    assert orbit.camera(64, 48).target == cam.target
    orbit.zoom(-3)
    assert orbit.distance == pytest.approx(before)
    orbit.zoom(1e6)  # never onto the target
    assert orbit.distance > 0 and orbit.camera(64, 48).eye != orbit.camera(64, 48).target


def test_keys_change_settings_and_only_image_changes_restart():
    state = ViewerState(OrbitCamera(HOME))
    start = state.render_key(64, 48)
    import glfw

    def press(name: str) -> str | None:
        binding = binding_for(*parse_key(name))
        assert binding is not None, name
        return state.apply(binding.action, binding.argument)

    press("1")
    assert state.sampler == "brdf" and state.render_key(64, 48) != start
    press("shift+4")
    press("S")
    assert state.samplers() == ("brdf", "fs")
    before = state.render_key(64, 48)
    for name in ("=", "=", "-", "]", "H", "O"):  # drawing only: no restart
        press(name)
    assert state.exposure == 0.5 and state.divider == pytest.approx(0.55) and state.show_help and not state.show_overlay
    assert state.render_key(64, 48) == before
    press("V")
    assert state.visibility == "voxel"
    press("M")
    press("M")
    press("shift+M")
    assert state.spp == 64
    press("G")
    assert state.grid == (32, 128)
    assert "8192" in press("G")  # 64x256 is refused, with the reason
    assert state.grid == (32, 128)
    for _ in range(5):
        press("shift+G")
    assert state.grid == (1, 4) and press("shift+G") is None and state.grid == (1, 2)
    assert "at least 2 cells" in press("shift+G") and state.grid == (1, 2)
    state.spp = 1
    assert "already" in press("shift+M") and state.spp == 1
    assert binding_for(glfw.KEY_S, glfw.MOD_CONTROL) is None
    assert binding_for(*parse_key("Esc")).action == "quit"


def test_help_lists_every_key():
    text = "\n".join(" ".join(row) for row in help_rows())
    for binding in BINDINGS:
        label = binding.group or binding.label
        assert re.search(rf"(^|\n){re.escape(label)} ", text), label
        if binding.group:  # each sampler of a group is listed with its key
            assert f"{binding.key} {binding.argument}" in text


def test_docs_mirror_the_key_table():
    section = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "viewer.md").read_text(encoding="utf-8")
    for label, _ in help_rows():
        if label:
            assert f"`{label}`" in section, label


def test_accumulation_is_the_mean_of_frames():
    state = ViewerState(OrbitCamera(HOME))
    acc = Accumulation()
    acc.restart(state.render_key(4, 3))
    frames = [np.random.default_rng(k).random((3, 4, 3), dtype=np.float32) for k in range(5)]
    for frame in frames:
        acc.add({"fs": frame}, {"fs": 0.1})
    assert acc.frames == 5
    np.testing.assert_array_equal(acc.mean("fs"), np.mean(np.array(frames, np.float64), axis=0).astype(np.float32))


@pytest.mark.parametrize("text, message", [
    ("key 2\nfly 3", "s.txt:2: unknown command 'fly'"),
    ("press up", "unknown mouse button"),
    ("sleep -1", "sleep needs a number of seconds >= 0"),
    ("key", "s.txt:1: key takes 1 arguments, got 0"),
    ("key nosuchkey", "s.txt:1: unknown key 'nosuchkey'"),
    ("drag sideways 1 2", "unknown mouse button"),
    ("wait-frames two", "expects a whole number"),
    ("resize 0 10", "whole numbers >= 1"),
])
def test_script_errors_name_the_line(text, message):
    with pytest.raises(FsglError, match=re.escape(message)):
        parse_script(text, "s.txt")


def test_script_parses_comments_and_modifiers():
    commands = parse_script("# a comment\n\nkey shift+2   # right sampler\ndrag shift+left 10 -4 3\n"
                            "press right\nrelease right\nsleep 0.5\nquit\n")
    assert [(c.name, c.args) for c in commands] == [("key", ("shift+2",)), ("drag", ("shift+left", "10", "-4", "3")),
                                                   ("press", ("right",)), ("release", ("right",)),
                                                   ("sleep", ("0.5",)), ("quit", ())]


def test_frames_in_bands_equal_whole_frames(offscreen):
    """The viewer renders a frame's lighting passes in bands of rows, to abandon it between
    two; the image is the same bit for bit, and an abandoned frame leaves nothing behind."""
    before = offscreen.render("mis", 32, frame=1)
    # Draws per frame: the centre passes, and with anti-aliasing one edge pass per further
    # sub-pixel position (ceil(M / aa) samples: one pass of `reference` here).
    edge_passes = DEFAULT_AA - 1
    for sampler, spp, passes in (("mis", 32, 1 + edge_passes), ("fs", 32, 1 + edge_passes),
                                 ("reference", 128, 2 + edge_passes)):
        calls = []
        hooks = RenderHooks(rows_per_draw=5, between_draws=lambda: calls.append(1))
        banded = offscreen.render(sampler, spp, frame=1, pixel_filter="center", hooks=hooks)
        np.testing.assert_array_equal(banded, offscreen.render(sampler, spp, frame=1, pixel_filter="center"),
                                      err_msg=sampler)
        assert len(calls) == passes * math.ceil(48 / 5)

    class Stop(Exception):
        pass

    def stop_at_third() -> None:
        calls.append(1)
        if len(calls) == 3:
            raise Stop

    calls = []
    with pytest.raises(Stop):
        offscreen.render("fs", 32, hooks=RenderHooks(rows_per_draw=5, between_draws=stop_at_third))
    np.testing.assert_array_equal(offscreen.render("mis", 32, frame=1), before)  # no scissor left behind
    with pytest.raises(FsglError, match="rows_per_draw must be a whole number >= 1"):
        offscreen.render("mis", 32, hooks=RenderHooks(rows_per_draw=0))


# -- in a window under Xvfb ---------------------------------------------------------------

@pytest.fixture(scope="session")
def xdisplay():
    """A private Xvfb server on a free display number (Xvfb picks it: -displayfd)."""
    if XVFB is None:
        pytest.skip("Xvfb is not installed (tools/setup.sh installs it: apt-get install xvfb)")
    read, write = os.pipe()
    server = subprocess.Popen([XVFB, "-displayfd", str(write), "-screen", "0", "640x480x24", "-nolisten", "tcp"],
                              pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        server.kill()
        pytest.fail("Xvfb did not start")
    previous = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = f":{number}"
    yield f":{number}"
    if previous is None:
        os.environ.pop("DISPLAY", None)
    else:
        os.environ["DISPLAY"] = previous
    server.terminate()
    server.wait(10)


@pytest.fixture(scope="module")
def scene():
    return load_scene(DEFAULT_SCENE).with_overrides(width=64, height=48)


@pytest.fixture(scope="module")
def offscreen(scene, gl_ctx):
    from fsgl.renderer import Renderer

    renderer = Renderer(scene, gl_ctx)
    yield renderer
    renderer.release()


def fsgl_view(display: str, folder: Path, script: str, *args: str,
              timeout: float = 300) -> tuple[subprocess.CompletedProcess, list[dict]]:
    """`fsgl view --script` as a user runs it (a subprocess: the window's GLX context and
    this process's EGL context do not mix in one thread); the screenshots' settings."""
    path = folder / "script.txt"
    path.write_text(script)
    result = subprocess.run([sys.executable, "-m", "fsgl", "view", "--width", "64", "--height", "48", "--scale", "1",
                             *args, "--script", str(path), "--screenshot-dir", str(folder)],
                            capture_output=True, text=True, timeout=timeout, env={**os.environ, "DISPLAY": display})
    names = re.findall(r"^wrote \S+, \S+ and (\S+\.json) \(", result.stdout, re.MULTILINE)
    return result, [json.loads((folder / name).read_text()) for name in names]


def expected_image(renderer, shot: dict) -> np.ndarray:
    """What the viewer accumulated, rendered offscreen: the mean of frames 0..N-1."""
    camera = Camera(**{k: tuple(v) if isinstance(v, list) else v for k, v in shot["camera"].items()})
    total = np.zeros((camera.height, camera.width, 3), np.float64)
    for frame in range(shot["frames"]):
        total += renderer.render(shot["sampler"], shot["spp"], grid=tuple(shot["grid"]), seed=shot["seed"],
                                 camera=camera, visibility=shot["visibility"], frame=frame,
                                 pixel_filter="center")  # the viewer's frames move over the pixel
    return (total / shot["frames"]).astype(np.float32)


SESSION = """
wait-frames 2
screenshot               # fs, 2 frames
key O
grab {folder}/window.png
key 1                    # brdf
key S                    # split view, right: fs
key shift+4
move 32 24
drag left 32 0           # on the divider (the middle): to the right edge
grab {folder}/divider.png
key [                    # back to the middle
key [
key [
key [
key [
key [
key [
key [
key [
key [
key O
wait-frames 2
screenshot               # brdf and fs, 2 frames each
move 20 20
drag left -20 6          # orbit
wait-frames 1
screenshot
key shift+G
key shift+G
key shift+G              # grid 2x8: fs cannot take M = 32 samples
wait-frames 1
key G
wait-frames 1
screenshot               # grid 4x16, the render error gone
key S
resize 80 60
wait-frames 1
screenshot
key H
grab {folder}/help.png
key Esc
key 1                    # never run: the viewer has quit
"""


def test_scripted_session_screenshots_equal_offscreen_renders(xdisplay, scene, offscreen, tmp_path):
    result, shots = fsgl_view(xdisplay, tmp_path, SESSION.format(folder=tmp_path), "--sampler", "fs")
    assert result.returncode == 0, result.stderr  # also: no GL error (the viewer checks at every draw)
    # The render error was one line on stderr and the viewer went on.
    assert result.stderr == ("fsgl: --spp 32 is more than the 16 cells of the 2x8 grid, and fs takes each "
                             "cell at most once; use --spp 16 or less, or a larger --grid\n")
    assert [(s["sampler"], s["frames"]) for s in shots] == [("fs", 2), ("brdf", 2), ("fs", 2), ("brdf", 1),
                                                             ("fs", 1), ("brdf", 1), ("fs", 1), ("brdf", 1)]
    home = {"eye": list(scene.camera.eye), "target": list(scene.camera.target), "up": list(scene.camera.up),
            "fov_y": scene.camera.fov_y, "width": 64, "height": 48}
    assert shots[0]["camera"] == shots[1]["camera"] == home       # untouched: the scene's camera
    assert shots[3]["camera"]["eye"] != home["eye"]               # orbited
    assert (shots[-1]["camera"]["width"], shots[-1]["camera"]["height"]) == (80, 60)  # resized, scale 1
    assert shots[5]["grid"] == [4, 16]
    for shot in shots:
        exr, png = tmp_path / shot["exr"], tmp_path / shot["png"]
        assert re.fullmatch(rf"fsgl-\d{{8}}-\d{{6}}-{shot['sampler']}(-\d+)?\.exr", exr.name)
        hdr = read_image(exr)
        expected = expected_image(offscreen, shot)
        assert hdr.shape == expected.shape
        # The same renderer on the same kind of context: the same bits.
        np.testing.assert_array_equal(hdr, expected, err_msg=f"{shot}")
        # The PNG is what `fsgl render --out x.png --exposure E` writes for this image.
        np.testing.assert_array_equal(np.round(read_image(png) * 255).astype(np.uint8),
                                      tonemap(hdr, shot["exposure"]))
    # The window shows the PNG's tonemap of the image (GLSL vs numpy sRGB: within 1 of 255).
    window = np.round(read_image(tmp_path / "window.png") * 255).astype(int)
    assert window.shape == (48, 64, 3)
    assert np.abs(window - tonemap(read_image(tmp_path / shots[0]["exr"])).astype(int)).max() <= 1
    # The divider, dragged from the middle to the right edge, is drawn in the last column only.
    divider = np.round(read_image(tmp_path / "divider.png") * 255).astype(int)
    assert (divider[:, 63] == [255, 217, 51]).all() and not (divider[:, 31] == [255, 217, 51]).all()
    assert read_image(tmp_path / "help.png").shape == (60, 80, 3)


@pytest.mark.parametrize("backend", ["process", "inline"])
def test_every_grab_shows_the_window_upright(xdisplay, tmp_path, backend):
    """Window grabs: one while a frame renders (inline: in the same loop iteration, when
    the renderer has just left its own framebuffer bound: a GL error ended the viewer),
    then a second grab in a row and grabs right after keys, each equal to the tonemap of
    the screenshot (they were upside down: llvmpipe kept the window's gl_FragCoord flip for
    the grab's framebuffer when no uniform of the display had changed)."""
    names = ("first", "again", "after-key", "after-exposure", "again-2")
    script = ("key O\nwait-frames 1\ngrab {during}\nwait-frames 2\nscreenshot\ngrab {0}\ngrab {1}\nkey [\n"
              "grab {2}\nkey =\ngrab {3}\ngrab {4}\nquit\n").format(
        *(tmp_path / f"{name}.png" for name in names), during=tmp_path / "during.png")
    extra = ("--inline",) if backend == "inline" else ()
    result, shots = fsgl_view(xdisplay, tmp_path, script, "--max-frames", "2", *extra)
    assert result.returncode == 0 and result.stderr == "", result.stderr  # no GL error
    assert shots[0]["frames"] == 2 and (tmp_path / "during.png").exists()
    hdr = read_image(tmp_path / shots[0]["exr"])
    errors = {}  # the largest difference from the tonemap of the screenshot, of 255
    for name, exposure in zip(names, (0.0, 0.0, 0.0, 0.5, 0.5)):
        window = np.round(read_image(tmp_path / f"{name}.png") * 255).astype(int)
        errors[name] = int(np.abs(window - tonemap(hdr, exposure).astype(int)).max())
    assert max(errors.values()) <= 1, errors


@pytest.mark.parametrize("drag_scale, size", [(None, (16, 12)), ("0.5", (32, 24))])
def test_drag_renders_at_drag_scale_then_refines(xdisplay, scene, offscreen, tmp_path, drag_scale, size):
    """While an orbit drag goes on, frames render at --drag-scale (default 1/4) and
    accumulate; from the release, at full scale again. Each screenshot is the offscreen
    render of its camera and size; a press without motion changes nothing."""
    script = ("move 20 20\npress left\nwait-frames 1\nscreenshot\nmove 30 22\nwait-frames 2\nscreenshot\n"
              "release left\nwait-frames 1\nscreenshot\nquit\n")
    extra = ("--drag-scale", drag_scale) if drag_scale else ()
    result, shots = fsgl_view(xdisplay, tmp_path, script, "--sampler", "fs", *extra)
    assert result.returncode == 0 and result.stderr == "", result.stderr
    sizes = [(s["camera"]["width"], s["camera"]["height"]) for s in shots]
    assert sizes == [(64, 48), size, (64, 48)] and [s["frames"] for s in shots] == [1, 2, 1]
    assert shots[0]["camera"]["eye"] == list(scene.camera.eye)  # pressed, not moved: the home camera
    assert shots[1]["camera"]["eye"] == shots[2]["camera"]["eye"] != shots[0]["camera"]["eye"]
    for shot in shots:
        np.testing.assert_array_equal(read_image(tmp_path / shot["exr"]), expected_image(offscreen, shot))


@pytest.mark.parametrize("backend", ["process", "inline"])
def test_a_change_cancels_the_frame_in_flight(xdisplay, scene, offscreen, tmp_path, backend):
    """A reference frame of M = 65536 at the home camera takes minutes here (1024 passes);
    a pan to where only sky is seen (cheap pixels), and later M halved back to 32, each
    abandon it between two passes, so the session ends in seconds; what is accumulated
    is only frames of the new settings, equal to their offscreen renders."""
    script = ("sleep 1\ndrag right 0 200000 1\nwait-frames 1\nscreenshot\ndrag right 0 -200000 1\nsleep 1\n"
              + "key shift+M\n" * 11 + "wait-frames 1\nscreenshot\nquit\n")
    extra = ("--inline",) if backend == "inline" else ()
    result, shots = fsgl_view(xdisplay, tmp_path, script, "--sampler", "reference", "--spp", "65536", *extra,
                              timeout=150)
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert [(s["spp"], s["frames"]) for s in shots] == [(65536, 1), (32, 1)]
    assert shots[0]["camera"]["eye"][1] > 1000  # the sky
    for shot in shots:  # inline frames: the window's context, within float rounding (as below)
        np.testing.assert_allclose(read_image(tmp_path / shot["exr"]), expected_image(offscreen, shot),
                                   rtol=1e-5 if extra else 0, atol=1e-7 if extra else 0)


def test_accumulated_fs_frames_approach_reference(xdisplay, scene, offscreen, tmp_path):
    script = "wait-frames 1\nscreenshot\nwait-frames 16\nscreenshot\nclose\n"
    result, shots = fsgl_view(xdisplay, tmp_path, script, "--inline", "--sampler", "fs")
    assert result.returncode == 0 and result.stderr == "", result.stderr
    one, sixteen = shots
    assert (one["frames"], sixteen["frames"]) == (1, 16)
    # Inline frames (rendered on the window's context) equal the offscreen renderer's too.
    np.testing.assert_allclose(read_image(tmp_path / one["exr"]), expected_image(offscreen, one),
                               rtol=1e-5, atol=1e-7)
    reference = offscreen.render("reference", 1024)
    first, last = (relative_mse(read_image(tmp_path / s["exr"]), reference) for s in shots)
    # The grid moves inside its cells frame by frame (grid_shift): the sun, smaller than a
    # cell, is found; measured 9.7 -> 0.32.
    assert last < first / 10, (first, last)


def test_no_display_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run([sys.executable, "-m", "fsgl", "view"], capture_output=True, text=True, env=env,
                            cwd=tmp_path, timeout=120)
    assert result.returncode == 1
    assert result.stderr == ("fsgl: no display for a window (DISPLAY is not set); "
                             "use `fsgl render` for offscreen images\n")
    assert result.stdout == ""


def test_unreachable_display_is_one_line(tmp_path):
    env = {**{k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}, "DISPLAY": ":987"}
    result = subprocess.run([sys.executable, "-m", "fsgl", "view"], capture_output=True, text=True, env=env,
                            cwd=tmp_path, timeout=120)
    assert result.returncode == 1
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("fsgl: no display for a window (glfw cannot open display :987")
    assert lines[0].endswith("use `fsgl render` for offscreen images")


def test_keys_from_the_command_line_and_screenshot_names(xdisplay, tmp_path):
    result, shots = fsgl_view(xdisplay, tmp_path, "key 2\nwait-frames 1\nkey P\nkey P\nkey Q\n",
                              "--width", "40", "--height", "30")
    assert result.returncode == 0, result.stderr
    first, second = (shot["exr"].rsplit(".", 1)[0] for shot in shots)
    assert re.fullmatch(r"fsgl-\d{8}-\d{6}-resample", first)
    # A second screenshot in the same second gets "-2"; the first is kept.
    assert second == f"{first}-2" or (re.fullmatch(r"fsgl-\d{8}-\d{6}-resample", second) and second > first)
    assert sorted(p.name for p in tmp_path.glob("fsgl-*")) == sorted(f"{stem}{suffix}" for stem in (first, second)
                                                                    for suffix in (".exr", ".png", ".json"))
    assert re.match(r"wrote \S+resample\.exr, \S+resample\.png and \S+resample\.json \(resample, exact "
                    r"visibility, M=32, grid 16x64, 1 frame, 40x30, exposure \+0\)\n", result.stdout)
    assert read_image(tmp_path / f"{first}.exr").shape == (30, 40, 3)
    assert [s["frames"] for s in shots] == [1, 1]
