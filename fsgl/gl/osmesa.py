"""Headless OpenGL through OSMesa (libOSMesa: Mesa's off-screen library, llvmpipe without EGL).

moderngl works on a context that another library made current: libOSMesa, through ctypes,
creates a core-profile context and makes it current, and OSMesaGetProcAddress is
moderngl's loader (``moderngl.create_context(context=...)`` calls the loader object's
``load_opengl_function``, ``release``, ``__enter__`` and ``__exit__``). fsgl renders
into its own framebuffers, so the context's own buffer is one pixel.
"""

from __future__ import annotations

import ctypes

import moderngl

from fsgl.errors import FsglError

# Debian's libosmesa6 ships libOSMesa.so.8; the unversioned name comes with a -dev package.
OSMESA_LIBRARIES = ("libOSMesa.so.8", "libOSMesa.so")
OSMESA_PACKAGE = "libosmesa6"

# osmesa.h
_OSMESA_FORMAT, _OSMESA_RGBA = 0x22, 0x1908
_OSMESA_DEPTH_BITS, _OSMESA_STENCIL_BITS = 0x30, 0x31
_OSMESA_PROFILE, _OSMESA_CORE_PROFILE = 0x33, 0x34
_OSMESA_CONTEXT_MAJOR_VERSION, _OSMESA_CONTEXT_MINOR_VERSION = 0x36, 0x37
_GL_UNSIGNED_BYTE = 0x1401


def _library() -> ctypes.CDLL:
    """libOSMesa with the prototypes fsgl calls, or a one-line FsglError naming the package."""
    for name in OSMESA_LIBRARIES:
        try:
            lib = ctypes.CDLL(name)
            break
        except OSError:
            continue
    else:
        raise FsglError(f"OSMesa is not installed (no {' or '.join(OSMESA_LIBRARIES)}); "
                        f"on Debian install: apt-get install {OSMESA_PACKAGE}")
    lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
    lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
    lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
    lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_int]
    lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
    lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
    lib.OSMesaDestroyContext.restype = None
    lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
    return lib


class OSMesaContext:
    """One OSMesa context, current on the thread that made it; what moderngl loads GL from."""

    def __init__(self, lib: ctypes.CDLL, version: tuple[int, int] | None) -> None:
        """A core-profile context of at least ``version``, or Mesa's default (compatibility)
        context where ``version`` is None; FsglError where OSMesa refuses it."""
        attributes = [_OSMESA_FORMAT, _OSMESA_RGBA, _OSMESA_DEPTH_BITS, 24, _OSMESA_STENCIL_BITS, 8]
        if version is not None:  # Mesa gives the newest core version at or above this one
            attributes += [_OSMESA_PROFILE, _OSMESA_CORE_PROFILE,
                           _OSMESA_CONTEXT_MAJOR_VERSION, version[0], _OSMESA_CONTEXT_MINOR_VERSION, version[1]]
        attributes.append(0)
        self._lib = lib
        self._handle = lib.OSMesaCreateContextAttribs((ctypes.c_int * len(attributes))(*attributes), None)
        if not self._handle:
            wanted = f"an OpenGL {version[0]}.{version[1]} core" if version else "a"
            raise FsglError(f"OSMesa could not create {wanted} context")
        self._pixel = (ctypes.c_ubyte * 4)()  # the context's own colour buffer, unused
        self.__enter__()

    def load_opengl_function(self, name: str) -> int:
        return self._lib.OSMesaGetProcAddress(name.encode()) or 0

    def __enter__(self) -> OSMesaContext:
        if not self._lib.OSMesaMakeCurrent(self._handle, self._pixel, _GL_UNSIGNED_BYTE, 1, 1):
            raise FsglError("OSMesa could not make its context current")
        return self

    def __exit__(self, *exc: object) -> None:
        pass  # the context stays current: fsgl keeps one context per thread

    def release(self) -> None:
        """Destroy the context (moderngl's Context.release calls this); safe to repeat."""
        if self._handle:
            self._lib.OSMesaDestroyContext(self._handle)
            self._handle = None


def create_osmesa_context(require: int) -> moderngl.Context:
    """A moderngl context on OSMesa of at least GL ``require`` (e.g. 430) where Mesa has one,
    else on Mesa's default context so that the caller can name the version there is."""
    lib = _library()
    try:
        raw = OSMesaContext(lib, (require // 100, require % 100 // 10))
    except FsglError:  # OSMesa refuses a version it lacks, as EGL does
        raw = OSMesaContext(lib, None)
    try:
        # standalone: no default framebuffer is looked for, as on EGL; require=0: the
        # caller checks the version (fsgl.gl.context.check_version).
        return moderngl.create_context(require=0, standalone=True, context=raw)
    except Exception as exc:  # moderngl raises bare Exception / ValueError
        raw.release()
        raise FsglError(f"moderngl cannot use the OSMesa context ({' '.join(str(exc).split())})") from None
