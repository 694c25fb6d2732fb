"""Buffer textures (GL_TEXTURE_BUFFER): an array read in GLSL as ``texelFetch(table, i)``.

fsgl's shaders read their large arrays (the environment map, its sampling tables and the
BVH) one item at a time with texelFetch. As a 2D texture, an array's item i sat at texel
(i mod 4096, i div 4096), and llvmpipe fetched it through a function per texture that
looks up the mip level's strides lane by lane before its gather; a buffer texture's fetch
is one gather, inlined, that the compiler overlaps with the shader's other work
(tools/bench_texel_fetch.py, random reads of a 1M-texel table: 0.6-0.85x the time of the
2D texture's in R32F, 0.5-1.0x in RGBA32UI; on a GPU the two are the same hardware path).
A buffer texture also has no rows to pad or to run out of: GL_MAX_TEXTURE_BUFFER_SIZE
texels (2^27 on llvmpipe).

moderngl makes no buffer textures: this module makes them with GL 4.5's direct-state
calls, loaded through the context's own loader (EGL, OSMesa or a window's), around a
moderngl Buffer that holds the data. ``use(unit)`` and ``release()`` are those of a
moderngl Texture, so callers bind either kind alike.
"""

from __future__ import annotations

import ctypes
import weakref

import moderngl
import numpy as np

from fsgl.errors import FsglError
from fsgl.gl.texel_textures import never_power_of_two

_GL_TEXTURE_BUFFER = 0x8C2A
_GL_MAX_TEXTURE_BUFFER_SIZE = 0x8C2B
# The sized formats fsgl reads: (numpy dtype, components) -> GL internal format.
_FORMATS = {("f4", 1): 0x822E,   # GL_R32F
            ("f4", 4): 0x8814,   # GL_RGBA32F
            ("u4", 1): 0x8236,   # GL_R32UI
            ("u4", 4): 0x8D70}   # GL_RGBA32UI

_uint, _int, _enum = ctypes.c_uint, ctypes.c_int, ctypes.c_uint


class _GlCalls:
    """The five GL functions, from one context's loader."""

    def __init__(self, ctx: moderngl.Context) -> None:
        loader = getattr(ctx.mglo, "_context", None)  # moderngl keeps the loader it was made with
        if loader is None or not hasattr(loader, "load_opengl_function"):
            raise FsglError("internal error: this moderngl context has no GL loader for buffer textures")

        def load(name: str, *argtypes: type) -> ctypes._CFuncPtr:
            address = loader.load_opengl_function(name)
            if not address:
                raise FsglError(f"the OpenGL driver lacks {name} (OpenGL 4.5), which fsgl's buffer textures need")
            return ctypes.CFUNCTYPE(None, *argtypes)(address)

        self.create = load("glCreateTextures", _enum, _int, ctypes.POINTER(_uint))
        self.attach = load("glTextureBuffer", _uint, _enum, _uint)
        self.bind_unit = load("glBindTextureUnit", _uint, _uint)
        self.delete = load("glDeleteTextures", _int, ctypes.POINTER(_uint))
        self.get_integer = load("glGetIntegerv", _enum, ctypes.POINTER(_int))


# Per context, forgotten with it: function pointers may differ by context (EGL, OSMesa, a window).
_calls: weakref.WeakKeyDictionary[moderngl.Context, _GlCalls] = weakref.WeakKeyDictionary()


def _gl(ctx: moderngl.Context) -> _GlCalls:
    if ctx not in _calls:
        _calls[ctx] = _GlCalls(ctx)
    return _calls[ctx]


def max_texels(ctx: moderngl.Context) -> int:
    """GL_MAX_TEXTURE_BUFFER_SIZE: the most texels of one buffer texture on ``ctx``."""
    value = _int(0)
    _gl(ctx).get_integer(_GL_MAX_TEXTURE_BUFFER_SIZE, ctypes.byref(value))
    return value.value


class BufferTexture:
    """Items of float32 or uint32 words (``components`` an item: 1 or 4) as the texels of a
    buffer texture, texel i = item i: ``array``'s, or with ``array=None`` ``items`` items
    that ``write`` fills (a large array in bands, never all on the host at once). With
    ``pad`` its texel count is never a power of two (one spare texel where it would be;
    llvmpipe keys a shader variant on it, see fsgl/gl/texel_textures.py); without, it is
    exactly the item count (for an array whose size the shader is told: the environment
    map's). ``what`` names the array in the error of one larger than ``limit`` texels
    (default: the driver's ``max_texels``)."""

    def __init__(self, ctx: moderngl.Context, array: np.ndarray | None, components: int, what: str,
                 limit: int | None = None, *, pad: bool = True, items: int = 0,
                 dtype: np.dtype | type = np.float32) -> None:
        values = None if array is None else np.ascontiguousarray(array)
        if values is not None:
            dtype, items = values.dtype, values.size // components
        kind = {np.dtype(np.float32): "f4", np.dtype(np.uint32): "u4"}.get(np.dtype(dtype))
        if kind is None or (kind, components) not in _FORMATS:
            raise FsglError(f"internal error: no buffer texture of {components} x {np.dtype(dtype)}")
        items = max(1, items)
        texels = never_power_of_two(items) if pad else items
        limit = limit or max_texels(ctx)
        if texels > limit:
            raise FsglError(f"{what} needs {texels} texels; this OpenGL driver's buffer textures hold at "
                            f"most {limit} (GL_MAX_TEXTURE_BUFFER_SIZE)")
        self._ctx = ctx
        self._item_bytes = components * 4
        self.buffer = ctx.buffer(reserve=texels * self._item_bytes)
        self.texels = texels
        if values is not None and values.size:
            self.write(values)
        name = _uint(0)
        gl = _gl(ctx)
        gl.create(_GL_TEXTURE_BUFFER, 1, ctypes.byref(name))
        gl.attach(name.value, _FORMATS[kind, components], self.buffer.glo)
        self.glo = name.value

    def write(self, values: np.ndarray, first: int = 0) -> None:
        """Items ``first``, ``first + 1``, ... from ``values`` (read in place, no copy)."""
        self.buffer.write(np.ascontiguousarray(values).reshape(-1), offset=first * self._item_bytes)

    def use(self, unit: int) -> None:
        """Bind to texture unit ``unit`` (a samplerBuffer / usamplerBuffer there reads it)."""
        _gl(self._ctx).bind_unit(unit, self.glo)

    def release(self) -> None:
        if self.glo:
            name = _uint(self.glo)
            _gl(self._ctx).delete(1, ctypes.byref(name))
            self.glo = 0
            self.buffer.release()
