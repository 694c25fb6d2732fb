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
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FsglError(
            f"no usable OpenGL {require // 100}.{require % 100 // 10} driver through EGL "
            f"({reason}); on Debian install: apt-get install {_EGL_PACKAGES}"
        ) from None
    check_version(ctx, require)
    return ctx


def check_version(ctx: moderngl.Context, require: int = MIN_GL_VERSION) -> None:
    if ctx.version_code < require:
        renderer = ctx.info.get("GL_RENDERER", "unknown renderer")
        ctx.release()
        raise FsglError(
            f"OpenGL {ctx.version_code // 100}.{ctx.version_code % 100 // 10} from {renderer} "
            f"is too old: fsgl needs {require // 100}.{require % 100 // 10} or newer"
        )
