"""OpenGL plumbing: context creation and the one GLSL loader."""

from fsgl.gl.context import MIN_GL_VERSION, create_headless_context, make_current
from fsgl.gl.shaders import ShaderLoader

__all__ = ["MIN_GL_VERSION", "ShaderLoader", "create_headless_context", "make_current"]
