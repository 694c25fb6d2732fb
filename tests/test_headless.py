"""The headless context: EGL or OSMesa (`--gl`, FSGL_GL), the EGL device (`--device`,
FSGL_EGL_DEVICE, CUDA_VISIBLE_DEVICES), EGL's fallback to OSMesa, and `fsgl info`.

Both backends are real here (Mesa's llvmpipe behind each); EGL is made to fail for real by
pointing glvnd at no vendor library, as on a machine without Mesa's EGL. OSMesa contexts
are made in subprocesses: one thread should not hold contexts of both libraries.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fsgl.gl.osmesa as osmesa_module
from fsgl.errors import FsglError
from fsgl.gl.context import DEVICE_VARIABLE, GL_VARIABLE, create_headless_context
from fsgl.gl.egl_devices import EglDevice, cuda_visible_device, list_egl_devices, visible_cuda_entries
from fsgl.image_io import read_image
from fsgl.info import LIMITS

ROOT = Path(__file__).resolve().parent.parent
RENDER = ["render", "--width", "24", "--height", "18", "--spp", "4", "--quiet"]
NO_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/none.json"}  # glvnd finds no EGL driver
CHOICE_VARIABLES = (GL_VARIABLE, DEVICE_VARIABLE, "CUDA_VISIBLE_DEVICES")


def run_cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """`python -m fsgl ARGS` with none of the variables that choose a context but ``env``'s."""
    base = {name: value for name, value in os.environ.items() if name not in CHOICE_VARIABLES}
    return subprocess.run([sys.executable, "-m", "fsgl", *args], capture_output=True, text=True,
                          env={**base, **(env or {})}, timeout=300)


def render(tmp_path: Path, name: str, *args: str, env: dict[str, str] | None = None) -> tuple[np.ndarray, str]:
    out = tmp_path / f"{name}.exr"
    result = run_cli(*RENDER, "--out", str(out), *args, env=env)
    assert result.returncode == 0, result.stderr
    return read_image(out), result.stderr


@pytest.fixture(scope="module")
def egl_image(tmp_path_factory) -> np.ndarray:
    image, stderr = render(tmp_path_factory.mktemp("egl"), "egl", "--gl", "egl")
    assert stderr == ""
    return image


def assert_same_render(image: np.ndarray, egl: np.ndarray, gl_ctx) -> None:
    if "llvmpipe" in gl_ctx.info["GL_RENDERER"]:  # the same rasteriser behind both: the same bits
        np.testing.assert_array_equal(image, egl)
    else:  # a GPU's EGL against llvmpipe: rounding may flip a few shadow rays
        close = np.abs(image - egl) <= 1e-4 * np.abs(egl) + 1e-6
        assert close.all(axis=-1).mean() > 0.99


def test_egl_and_osmesa_render_the_same_image(tmp_path, egl_image, gl_ctx):
    image, stderr = render(tmp_path, "osmesa", "--gl", "osmesa")
    assert stderr == ""
    assert_same_render(image, egl_image, gl_ctx)


def test_where_egl_cannot_start_osmesa_renders_with_a_one_line_warning(tmp_path, egl_image, gl_ctx):
    image, stderr = render(tmp_path, "fallback", env=NO_EGL)
    assert re.fullmatch(r"fsgl: warning: EGL cannot start \(.+\); rendering through OSMesa instead .*\n", stderr)
    assert_same_render(image, egl_image, gl_ctx)


def test_fsgl_gl_variable_chooses_the_backend_and_the_option_wins():
    assert "backend      osmesa (FSGL_GL=osmesa)" in run_cli("info", env={GL_VARIABLE: "osmesa"}).stdout
    assert "backend      egl, EGL device 0 (--gl egl)" in run_cli("info", "--gl", "egl",
                                                                   env={GL_VARIABLE: "osmesa"}).stdout


def test_info_names_backend_devices_driver_and_limits():
    result = run_cli("info")
    assert result.returncode == 0 and result.stderr == "", result.stderr
    out = result.stdout
    assert "backend      egl, EGL device 0 (the first EGL device)" in out
    assert re.search(r"^  \* 0: ", out, re.MULTILINE)  # the device in use is marked
    for line in ("GL vendor", "GL renderer", "GL version"):
        assert re.search(rf"^{line} +\S", out, re.MULTILINE), line
    for limit in LIMITS:
        assert re.search(rf"^  {limit.name} +\d", out, re.MULTILINE), limit.name
    assert "TOO SMALL" not in out


def test_info_without_egl_says_so_and_uses_osmesa():
    result = run_cli("info", env=NO_EGL)
    assert result.returncode == 0
    assert "backend      osmesa (EGL cannot start" in result.stdout
    assert re.search(r"^EGL devices  0 \(.+\)$", result.stdout, re.MULTILINE)  # why there are none
    assert result.stderr.startswith("fsgl: warning: EGL cannot start") and result.stderr.count("\n") == 1


def test_info_lists_every_limit_that_fsgl_reads():
    read = {name for path in (ROOT / "fsgl").rglob("*.py")
            for name in re.findall(r"[\"'](GL_MAX_\w+)[\"']", path.read_text(encoding="utf-8"))}
    assert read and read <= {limit.name for limit in LIMITS}


@pytest.mark.parametrize("args, env, message", [
    (["--device", "7"], {}, "fsgl: there is no EGL device 7: EGL lists 1 device"),
    ([], {DEVICE_VARIABLE: "7"}, f"fsgl: {DEVICE_VARIABLE}=7: there is no EGL device 7"),
    ([], {DEVICE_VARIABLE: "gpu1"}, f"fsgl: {DEVICE_VARIABLE}='gpu1' is not an EGL device number"),
    (["--device", "-1"], {}, "must be at least 0"),
    (["--gl", "osmesa", "--device", "0"], {}, "--device 0 picks an EGL device; it does not apply to --gl osmesa"),
    ([], {GL_VARIABLE: "vulkan"}, f"fsgl: {GL_VARIABLE}='vulkan' is not a GL backend; use egl or osmesa"),
    (["--gl", "vulkan"], {}, "invalid choice: 'vulkan'"),
    (["--device", "0"], NO_EGL, "there is no EGL device 0: EGL lists no devices"),  # never OSMesa instead
])
def test_bad_backend_or_device_is_a_one_line_error(tmp_path, args, env, message):
    out = tmp_path / "x.exr"
    result = run_cli(*RENDER, "--out", str(out), *args, env=env)
    assert result.returncode != 0
    assert message in result.stderr and result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert not out.exists()


def test_neither_egl_nor_osmesa_is_one_line_naming_both(tmp_path):
    # EGL has no driver, and Mesa's override makes OSMesa's llvmpipe an OpenGL 3.3 driver.
    result = run_cli(*RENDER, "--out", str(tmp_path / "x.exr"), env={**NO_EGL, "MESA_GL_VERSION_OVERRIDE": "3.3"})
    assert result.returncode == 1 and result.stderr.count("\n") == 1
    assert "through EGL" in result.stderr and "nor through OSMesa: OpenGL 3.3" in result.stderr
    assert "too old" in result.stderr


def test_missing_libosmesa_is_one_line_naming_the_package(monkeypatch):
    monkeypatch.setattr(osmesa_module, "OSMESA_LIBRARIES", ("libOSMesa-not-here.so.99",))
    with pytest.raises(FsglError, match=r"^OSMesa is not installed .*apt-get install libosmesa6$"):
        create_headless_context("osmesa")


def test_osmesa_context_renders_and_is_released():
    # In its own process (see the module doc); OSMesa unbinds the context it destroys.
    script = """
import ctypes
import numpy as np
from fsgl.gl import create_headless_context
from fsgl.gl.bindings import BINDING_FREE
lib = ctypes.CDLL("libOSMesa.so.8")
lib.OSMesaGetCurrentContext.restype = ctypes.c_void_p
for _ in range(2):
    ctx = create_headless_context("osmesa")
    assert lib.OSMesaGetCurrentContext()
    program = ctx.compute_shader(f'''#version 430
        layout(local_size_x = 4) in;
        layout(std430, binding = {BINDING_FREE}) buffer Out {{ float x[]; }};
        void main() {{ x[gl_GlobalInvocationID.x] = 2.0 * float(gl_GlobalInvocationID.x); }}''')
    buffer = ctx.buffer(reserve=16)
    buffer.bind_to_storage_buffer(BINDING_FREE)
    program.run(1)
    assert np.frombuffer(buffer.read(), np.float32).tolist() == [0, 2, 4, 6]
    framebuffer = ctx.simple_framebuffer((4, 4))
    framebuffer.use()
    ctx.clear(0.5, 0.25, 1.0, 1.0)
    assert np.frombuffer(framebuffer.read(components=4), np.uint8)[:4].tolist() == [128, 64, 255, 255]
    ctx.release()
    assert not lib.OSMesaGetCurrentContext()
print("ok")
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0 and result.stdout == "ok\n", result.stderr


# -- which EGL device -----------------------------------------------------------------------------
def test_egl_lists_mesa_devices():
    devices = list_egl_devices()
    assert devices.devices and [d.index for d in devices.devices] == list(range(len(devices.devices)))
    assert devices.describe().startswith(f"{len(devices.devices)} device")


def test_cuda_visible_devices_hiding_every_gpu_picks_the_software_device():
    if not any(d.software for d in list_egl_devices().devices):
        pytest.skip("no Mesa software EGL device")
    result = run_cli("info", env={"CUDA_VISIBLE_DEVICES": ""})
    software = next(d.index for d in list_egl_devices().devices if d.software)
    assert f"backend      egl, EGL device {software} (CUDA_VISIBLE_DEVICES='' hides every GPU)" in result.stdout


def software(index: int) -> EglDevice:
    return EglDevice(index, ("EGL_MESA_device_software",))


def gpu(index: int, cuda_id: int | None) -> EglDevice:
    return EglDevice(index, ("EGL_NV_device_cuda", "EGL_EXT_device_drm"), cuda_id, f"/dev/dri/card{index}")


def test_cuda_visible_devices_entries_as_cuda_reads_them():
    assert visible_cuda_entries("0,2") == ["0", "2"]
    assert visible_cuda_entries(" 3 , GPU-8f3a2b1c-0000-1111-2222-333344445555") == \
        ["3", "GPU-8f3a2b1c-0000-1111-2222-333344445555"]
    assert visible_cuda_entries("1,-1,2") == ["1"] and visible_cuda_entries("") == []


@pytest.mark.parametrize("devices, visible, chosen", [
    # The driver numbers the GPUs this process sees (CUDA's numbering): the first is CUDA 0.
    ([gpu(0, None), gpu(1, 0), software(2)], "1", 1),
    ([gpu(0, 1), gpu(1, None), gpu(2, 0)], "2,0", 2),
    # It numbers every GPU of the machine: more CUDA devices than visible, match the number.
    ([gpu(0, 0), gpu(1, 1), gpu(2, 2), software(3)], "2", 2),
    ([gpu(0, 1), gpu(1, 0)], "0", 1),
    # A UUID cannot be matched to a machine-wide number; Mesa alone gives no CUDA numbers.
    ([gpu(0, 0), gpu(1, 1)], "GPU-8f3a2b1c", None),
    ([software(0)], "0", None),
    # Every GPU hidden: the software device, where there is one.
    ([gpu(0, None), software(1)], "", 1),
    ([gpu(0, None), software(1)], "-1", 1),
    ([gpu(0, None)], "", None),
])
def test_cuda_visible_devices_picks_the_egl_device_of_that_gpu(devices, visible, chosen):
    pick = cuda_visible_device(devices, visible)
    assert (pick[0] if pick else None) == chosen
    if pick is not None:
        assert "CUDA_VISIBLE_DEVICES" in pick[1]


def test_device_descriptions():
    assert software(0).describe() == "0: Mesa software renderer"
    assert gpu(1, 0).describe() == "1: CUDA device 0, /dev/dri/card1"
    assert EglDevice(2, ()).describe() == "2: a device without details"


# -- `fsgl view` ----------------------------------------------------------------------------------
def test_view_render_process_renders_on_the_backend_asked_for(gl_ctx):
    """`fsgl view --gl osmesa`: the render process's frames equal an offscreen EGL render."""
    from fsgl.renderer import Renderer
    from fsgl.resources import DEFAULT_SCENE
    from fsgl.scene import load_scene
    from fsgl.viewer.backend import FrameJob, ProcessBackend

    scene = load_scene(DEFAULT_SCENE).with_overrides(width=24, height=18)
    job = FrameJob(1, ("brdf",), 4, (16, 64), 0, "exact", scene.camera, 0)
    backend = ProcessBackend(scene, "osmesa")
    try:
        backend.wait_ready()
        backend.submit(job)
        result = None
        while result is None:
            result = backend.poll(1.0)
    finally:
        backend.close()
    assert result.error is None
    refused = ProcessBackend(scene, "osmesa", 0)  # the options reach the render process
    try:
        with pytest.raises(FsglError, match="does not apply to --gl osmesa"):
            refused.wait_ready()
    finally:
        refused.close()
    offscreen = Renderer(scene, gl_ctx)
    try:
        expected = offscreen.render("brdf", 4, grid=(16, 64), seed=0, camera=scene.camera, visibility="exact")
    finally:
        offscreen.release()
    assert_same_render(result.images["brdf"], expected, gl_ctx)


def test_view_inline_refuses_gl_and_device(capsys):
    from fsgl.cli import main
    assert main(["view", "--inline", "--gl", "osmesa"]) == 1
    assert capsys.readouterr().err == ("fsgl: --gl and --device choose the render process's headless context; "
                                       "--inline renders on the window's own context\n")
