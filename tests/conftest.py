"""Shared fixtures: one headless GL context for the whole run, small scenes."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import signal
import struct
import termios
import time
from pathlib import Path

# pyrender (PyOpenGL) picks its platform at first import: headless EGL, like fsgl.
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

# pytest-xdist's workers start with SIGINT ignored, and a child inherits an ignored signal
# (Python then installs no KeyboardInterrupt handler): the Ctrl-C tests' fsgl processes
# must get SIGINT as a user's would.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

import numpy as np
import pytest

from fsgl.gl import ShaderLoader, create_headless_context, make_current
from fsgl.geometry import shadow_offsets
from fsgl.gl.bindings import BINDING_FREE
from fsgl.renderer import Renderer
from fsgl.visibility import visibility_defines

KERNELS = Path(__file__).resolve().parent / "glsl"  # GLSL test kernels (not shipped in the wheel)
RAY_BINDING, RESULT_BINDING = BINDING_FREE, BINDING_FREE + 1  # tests/glsl/visibility_rays.comp


@pytest.fixture(scope="session")
def gl_ctx():
    ctx = create_headless_context()
    yield ctx
    ctx.release()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


def flat_shaded(mesh):
    """A copy with one vertex per face corner, so the vertex normals are the face normals."""
    mesh = mesh.copy()
    mesh.unmerge_vertices()
    return mesh


def shadow_queries(renderer: Renderer, mode: str, positions: np.ndarray, normals: np.ndarray,
                   directions: np.ndarray) -> np.ndarray:
    """occluded(position, normal, offset, direction) of glsl/visibility/visibility.glsl, per
    ray, with the offset of a triangle at the position (fsgl.geometry.shadow_offsets)."""
    ctx = renderer.ctx
    structure = renderer.visibility_structure(mode)
    program = ShaderLoader(ctx).compute(str(KERNELS / "visibility_rays.comp"), visibility_defines(mode))
    rays = np.zeros((len(positions), 3, 4), np.float32)
    rays[:, 0, :3], rays[:, 1, :3], rays[:, 2, :3] = positions, normals, directions
    rays[:, 1, 3] = shadow_offsets(np.asarray(positions)[:, None, :])
    ray_buffer, result_buffer = ctx.buffer(rays.tobytes()), ctx.buffer(reserve=4 * len(positions))
    try:
        structure.bind(program)
        if "shadow_offset" in program:
            program["shadow_offset"].value = renderer.geometry.cube_shadow_offset()
        ray_buffer.bind_to_storage_buffer(RAY_BINDING)
        result_buffer.bind_to_storage_buffer(RESULT_BINDING)
        program["ray_count"].value = len(positions)
        program.run(group_x=(len(positions) + 63) // 64)
        return np.frombuffer(result_buffer.read(), np.uint32).astype(bool)
    finally:
        for obj in (ray_buffer, result_buffer):
            obj.release()


def open_terminal(columns: int = 120, rows: int = 30) -> tuple[int, int]:
    """(controller, terminal) file descriptors of a pseudo-terminal of this size, for a
    subprocess whose stderr must be a terminal (a pty starts 0 columns wide: tqdm then
    draws nothing)."""
    controller, terminal = pty.openpty()
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    return controller, terminal


def read_terminal(controller: int, until: bytes | None = None, timeout: float = 60.0) -> bytes:
    """What the terminal's processes wrote: up to and including ``until``, or until they
    all closed it (None), or ``timeout`` seconds."""
    seen, deadline = b"", time.monotonic() + timeout
    while time.monotonic() < deadline and (until is None or until not in seen):
        if select.select([controller], [], [], 0.5)[0]:
            try:
                chunk = os.read(controller, 4096)
            except OSError:  # EIO: every writer has closed the terminal
                break
            if not chunk:
                break
            seen += chunk
    return seen


@pytest.fixture(autouse=True)
def gl_ctx_current(request):
    """Every test starts with the session's context current (where the session made one):
    a test that makes a context of its own current would otherwise leave the next test's
    GL calls on it, where the names of gl_ctx's programs and buffers mean other objects."""
    if "gl_ctx" in request.fixturenames:
        make_current(request.getfixturevalue("gl_ctx"))
