"""A glfw window with an OpenGL 4.3 core context, for ``fsgl view``.

    window = Window.open(640, 480, "fsgl")     # or a one-line FsglError
    window.ctx                                 # moderngl context of the window
    window.close()                             # releases the context, ends glfw

Without a display (no DISPLAY / WAYLAND_DISPLAY, or glfw cannot reach it) the error says
so in one line and points to ``fsgl render``, which needs none.
"""

from __future__ import annotations

import os
from typing import Any

import glfw
import moderngl

from fsgl.errors import FsglError
from fsgl.gl.context import MIN_GL_VERSION, check_version

NO_DISPLAY_HINT = "use `fsgl render` for offscreen images"


def display_problem() -> str | None:
    """Why no window can open here (no display named in the environment), or None."""
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    return f"no display for a window (DISPLAY is not set); {NO_DISPLAY_HINT}"


class _GlfwErrors:
    """glfw's error callback, keeping the last message for a one-line FsglError
    (the glfw package would otherwise issue a warning per error)."""

    def __init__(self) -> None:
        self.last: str | None = None

    def __call__(self, code: int, description: bytes) -> None:
        self.last = description.decode("utf-8", "replace") if description else f"glfw error {code:#x}"

    def take(self) -> str:
        message, self.last = self.last, None
        return message or "unknown glfw error"


_errors = _GlfwErrors()


class Window:
    """A visible (or hidden) glfw window whose GL 4.3+ core context is current on the
    calling thread, with a moderngl context on it. glfw is initialised by the first
    window and terminated when it is closed; one Window at a time."""

    def __init__(self, handle: Any, ctx: moderngl.Context) -> None:
        self.handle, self.ctx = handle, ctx

    @classmethod
    def open(cls, width: int, height: int, title: str, *, visible: bool = True,
             require: int = MIN_GL_VERSION) -> "Window":
        problem = display_problem()
        if problem:
            raise FsglError(problem)
        glfw.set_error_callback(_errors)
        if not glfw.init():
            where = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            raise FsglError(f"no display for a window (glfw cannot open display {where}: "
                            f"{_errors.take()}); {NO_DISPLAY_HINT}")
        try:
            glfw.default_window_hints()
            glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, require // 100)
            glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, require % 100 // 10)
            glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
            glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
            glfw.window_hint(glfw.VISIBLE, bool(visible))
            handle = glfw.create_window(int(width), int(height), title, None, None)
            if not handle:
                raise FsglError(f"cannot open a window with an OpenGL {require // 100}.{require % 100 // 10} "
                                f"core context ({_errors.take()}); {NO_DISPLAY_HINT}")
            glfw.make_context_current(handle)
            try:
                ctx = moderngl.create_context(require=require)
            except Exception as exc:  # glcontext raises bare Exception
                glfw.destroy_window(handle)
                raise FsglError(f"cannot use the window's OpenGL context ({' '.join(str(exc).split())}); "
                                f"{NO_DISPLAY_HINT}") from None
            check_version(ctx, require)
        except BaseException:
            glfw.terminate()
            raise
        return cls(handle, ctx)

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        width, height = glfw.get_framebuffer_size(self.handle)
        return int(width), int(height)

    @property
    def size(self) -> tuple[int, int]:
        width, height = glfw.get_window_size(self.handle)
        return int(width), int(height)

    def close(self) -> None:
        """Release the context and the window, and end glfw. Safe to call twice."""
        if self.handle is None:
            return
        self.ctx.release()
        glfw.destroy_window(self.handle)
        self.handle = None
        glfw.terminate()
