"""Shared fixtures: one headless GL context for the whole run, small scenes."""

from __future__ import annotations

import os

# pyrender (PyOpenGL) picks its platform at first import: headless EGL, like fsgl.
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np
import pytest

from fsgl.gl import create_headless_context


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
