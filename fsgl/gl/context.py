"""The one entry point for a headless OpenGL context: EGL (Mesa llvmpipe on a CPU, the vendor
driver on a GPU) or OSMesa (Mesa's off-screen library), and the version check.

Which backend: the ``gl`` argument (``--gl``), else FSGL_GL, else EGL, and where EGL cannot
start, OSMesa with a one-line warning. Which EGL device: ``device`` (``--device``), else
FSGL_EGL_DEVICE, else the device CUDA_VISIBLE_DEVICES gives this process where the driver
tells CUDA numbers (fsgl.gl.egl_devices), else EGL device 0. A device asked for is never
swapped for another backend: it is used, or it is an error.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import moderngl

from fsgl.errors import FsglError
from fsgl.gl.egl_devices import cuda_visible_device, list_egl_devices
from fsgl.gl.osmesa import create_osmesa_context

MIN_GL_VERSION = 430  # storage buffers and compute shaders
BACKENDS = ("egl", "osmesa")
GL_VARIABLE, DEVICE_VARIABLE = "FSGL_GL", "FSGL_EGL_DEVICE"

_EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri"


@dataclass(frozen=True)
class Headless:
    """How a context was made (its ``ctx.extra``): what `fsgl info` reports."""

    backend: str              # "egl" or "osmesa"
    device: int | None        # the EGL device; None on OSMesa
    why: str                  # the option, variable or rule that chose them


class EglCannotStart(FsglError):
    """EGL gives no context at all (no library, driver or device): OSMesa may stand in."""

    def __init__(self, message: str, reason: str) -> None:
        super().__init__(message)
        self.reason = reason  # EGL's own words


def create_headless_context(gl: str | None = None, device: int | None = None, *,
                            require: int = MIN_GL_VERSION) -> moderngl.Context:
    """A context of at least GL ``require`` on backend ``gl`` ("egl", "osmesa"; None: see the
    module doc) and EGL device ``device``, or a one-line FsglError."""
    backend, backend_why = _backend(gl)
    if backend == "osmesa":
        if device is not None:
            raise FsglError(f"--device {device} picks an EGL device; it does not apply to --gl osmesa")
        return _osmesa(require, backend_why)
    index, device_why, asked = _device(device)
    why = "; ".join(reason for reason in (backend_why, device_why) if reason)
    if backend == "egl" or asked:
        return _egl(require, index, why)
    try:
        return _egl(require, index, why)
    except EglCannotStart as exc:
        try:
            ctx = _osmesa(require, f"EGL cannot start ({exc.reason})")
        except FsglError as osmesa_error:
            raise FsglError(f"{exc}; nor through OSMesa: {osmesa_error}") from None
        warnings.warn(f"EGL cannot start ({exc.reason}); rendering through OSMesa instead "
                      f"(--gl osmesa skips EGL)", stacklevel=2)
        return ctx


def make_current(ctx: moderngl.Context) -> None:
    """Make ``ctx`` the calling thread's current context, and leave it so. Not moderngl's
    ``with ctx:``, whose exit (glcontext 3, EGL) leaves no context current at all."""
    ctx.__enter__()


def headless_of(ctx: moderngl.Context) -> Headless | None:
    """How ``ctx`` was made, where create_headless_context made it."""
    return ctx.extra if isinstance(ctx.extra, Headless) else None


def _backend(gl: str | None) -> tuple[str | None, str]:
    """(backend or None for EGL-then-OSMesa, why)."""
    if gl is not None:
        if gl not in BACKENDS:
            raise FsglError(f"unknown GL backend {gl!r}; use {' or '.join(BACKENDS)}")
        return gl, f"--gl {gl}"
    variable = os.environ.get(GL_VARIABLE, "").strip()
    if variable:
        if variable not in BACKENDS:
            raise FsglError(f"{GL_VARIABLE}={variable!r} is not a GL backend; use {' or '.join(BACKENDS)}")
        return variable, f"{GL_VARIABLE}={variable}"
    return None, ""


def _device(device: int | None) -> tuple[int | None, str, bool]:
    """(EGL device index or None for glcontext's default, why, whether it was asked for)."""
    if device is not None:
        return _existing_device(device), f"--device {device}", True
    variable = os.environ.get(DEVICE_VARIABLE, "").strip()
    if variable:
        if not variable.isdigit():
            raise FsglError(f"{DEVICE_VARIABLE}={variable!r} is not an EGL device number (0, 1, ...; "
                            f"`fsgl info` lists them)")
        index = int(variable)
        return _existing_device(index, f"{DEVICE_VARIABLE}={index}: "), f"{DEVICE_VARIABLE}={index}", True
    cuda_visible = os.environ.get("CUDA_VISIBLE_DEVICES")
    if cuda_visible is not None:
        chosen = cuda_visible_device(list_egl_devices().devices, cuda_visible)
        if chosen is not None:
            return chosen[0], chosen[1], False
    return None, "", False


def _existing_device(index: int, prefix: str = "") -> int:
    devices = list_egl_devices()
    if not 0 <= index < len(devices.devices):
        raise FsglError(f"{prefix}there is no EGL device {index}: EGL lists {devices.describe()}")
    return index


def _egl(require: int, device: int | None, why: str) -> moderngl.Context:
    options = {} if device is None else {"device_index": device}
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=require, **options)
    except Exception as exc:  # glcontext raises bare Exception / OSError / ValueError
        # EGL refuses a version the driver lacks (EGL_BAD_MATCH) just as it fails without
        # a driver: an older context tells the two apart, and which version there is.
        older = _older_egl_context(options)
        if older is not None:
            check_version(older, require)  # raises (and releases) where it is older
            older.release()
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise EglCannotStart(f"no usable OpenGL {_version(require)} driver through EGL ({reason}); "
                             f"on Debian install: apt-get install {_EGL_PACKAGES}", reason) from None
    check_version(ctx, require)
    ctx.extra = Headless("egl", device or 0, why or "the first EGL device")
    return ctx


def _older_egl_context(options: dict[str, int]) -> moderngl.Context | None:
    try:
        return moderngl.create_standalone_context(backend="egl", **options)  # moderngl's floor, GL 3.3
    except Exception:  # no driver at all: the caller reports it
        return None


def _osmesa(require: int, why: str) -> moderngl.Context:
    ctx = create_osmesa_context(require)
    check_version(ctx, require)
    ctx.extra = Headless("osmesa", None, why)
    return ctx


def check_version(ctx: moderngl.Context, require: int = MIN_GL_VERSION) -> None:
    """A one-line FsglError (and ``ctx`` released) where ``ctx`` is older than ``require``."""
    if ctx.version_code < require:
        version, renderer = ctx.version_code, ctx.info.get("GL_RENDERER", "unknown renderer")
        ctx.release()
        raise FsglError(
            f"OpenGL {_version(version)} from {renderer} is too old: fsgl needs {_version(require)} "
            f"or newer (storage buffers); update Mesa or the GPU driver"
        )


def _version(code: int) -> str:
    return f"{code // 100}.{code % 100 // 10}"
