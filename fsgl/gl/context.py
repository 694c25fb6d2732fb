"""Headless OpenGL through EGL (Mesa llvmpipe on a CPU, the vendor driver on a GPU)."""

from __future__ import annotations

import moderngl

from fsgl.errors import FsglError

MIN_GL_VERSION = 430  # storage buffers and compute shaders

_EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri"


def create_headless_context(require: int = MIN_GL_VERSION) -> moderngl.Context:
    """An EGL context of at least GL ``require`` (e.g. 430), or a one-line FsglError."""
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=require)
    except Exception as exc:  # glcontext raises bare Exception / OSError / ValueError
        # EGL refuses a version the driver lacks (EGL_BAD_MATCH) just as it fails without
        # a driver: an older context tells the two apart, and which version there is.
        older = _older_context()
        if older is not None:
            check_version(older, require)  # raises (and releases) where it is older
            older.release()
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FsglError(
            f"no usable OpenGL {_version(require)} driver through EGL "
            f"({reason}); on Debian install: apt-get install {_EGL_PACKAGES}"
        ) from None
    check_version(ctx, require)
    return ctx


def _older_context() -> moderngl.Context | None:
    try:
        return moderngl.create_standalone_context(backend="egl")  # moderngl's floor, GL 3.3
    except Exception:  # no driver at all: the caller reports it
        return None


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
