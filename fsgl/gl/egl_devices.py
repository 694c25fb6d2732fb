"""The EGL devices (EGL_EXT_device_enumeration, through ctypes on libEGL) and the one that
CUDA_VISIBLE_DEVICES names.

glcontext opens EGL device N (``device_index``) of the same eglQueryDevicesEXT list, so
the indices here are the ones ``--device`` and FSGL_EGL_DEVICE take. Mesa lists its
software device (EGL_MESA_device_software) and one per DRM render node; NVIDIA's driver
one per GPU, with its CUDA device number (EGL_NV_device_cuda). A missing library or
extension is a ``problem`` of the list, never an exception.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import re
from dataclasses import dataclass
from typing import Sequence

# eglext.h
EGL_EXTENSIONS = 0x3055
EGL_DRM_DEVICE_FILE_EXT = 0x3233
EGL_CUDA_DEVICE_NV = 0x323A
EGL_DRM_RENDER_NODE_FILE_EXT = 0x3377
MAX_DEVICES = 64

_CUDA_ENTRY = re.compile(r"\d+|GPU-[0-9a-fA-F-]+|MIG-\S+")  # what CUDA accepts in CUDA_VISIBLE_DEVICES


@dataclass(frozen=True)
class EglDevice:
    index: int
    extensions: tuple[str, ...]
    cuda_id: int | None = None        # EGL_CUDA_DEVICE_NV, where the driver has EGL_NV_device_cuda
    drm_file: str | None = None       # EGL_DRM_DEVICE_FILE_EXT
    render_node: str | None = None    # EGL_DRM_RENDER_NODE_FILE_EXT

    @property
    def software(self) -> bool:
        return "EGL_MESA_device_software" in self.extensions

    def describe(self) -> str:
        """``0: Mesa software renderer`` or ``1: CUDA device 0, /dev/dri/renderD128``."""
        parts = (["Mesa software renderer"] if self.software else []) + \
                ([f"CUDA device {self.cuda_id}"] if self.cuda_id is not None else []) + \
                [path for path in (self.render_node or self.drm_file,) if path]
        return f"{self.index}: {', '.join(parts) or 'a device without details'}"


@dataclass(frozen=True)
class EglDevices:
    devices: tuple[EglDevice, ...]
    problem: str | None = None        # why the list is empty or lacks details

    def describe(self) -> str:
        """``1 device (0: Mesa software renderer)``, for errors and `fsgl info`."""
        if not self.devices:
            return f"no devices ({self.problem})" if self.problem else "no devices"
        count = f"{len(self.devices)} device{'s' if len(self.devices) != 1 else ''}"
        return f"{count} ({'; '.join(d.describe() for d in self.devices)})"


def list_egl_devices() -> EglDevices:
    name = ctypes.util.find_library("EGL")
    if name is None:
        return EglDevices((), "libEGL is not installed")
    egl = ctypes.CDLL(name)
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    egl.eglQueryString.restype = ctypes.c_char_p
    egl.eglQueryString.argtypes = [ctypes.c_void_p, ctypes.c_int]
    client = (egl.eglQueryString(None, EGL_EXTENSIONS) or b"").decode().split()
    missing = [ext for ext in ("EGL_EXT_device_enumeration", "EGL_EXT_device_query") if ext not in client]
    if missing:
        return EglDevices((), f"this EGL lacks {' and '.join(missing)}")

    def function(name: str, restype: type, *argtypes: type):  # an extension function of libEGL
        return ctypes.CFUNCTYPE(restype, *argtypes)(egl.eglGetProcAddress(name.encode()))

    query_devices = function("eglQueryDevicesEXT", ctypes.c_uint, ctypes.c_int,
                             ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int))
    query_string = function("eglQueryDeviceStringEXT", ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)
    query_attribute = function("eglQueryDeviceAttribEXT", ctypes.c_uint, ctypes.c_void_p, ctypes.c_int,
                               ctypes.POINTER(ctypes.c_ssize_t))
    handles, count = (ctypes.c_void_p * MAX_DEVICES)(), ctypes.c_int()
    if not query_devices(MAX_DEVICES, handles, ctypes.byref(count)):
        return EglDevices((), "eglQueryDevicesEXT failed")

    def text(handle: int, what: int) -> str | None:
        value = query_string(handle, what)
        return value.decode() if value else None

    devices = []
    for index, handle in enumerate(handles[:count.value]):
        extensions = tuple((text(handle, EGL_EXTENSIONS) or "").split())
        cuda_id = None
        if "EGL_NV_device_cuda" in extensions:
            value = ctypes.c_ssize_t(-1)
            if query_attribute(handle, EGL_CUDA_DEVICE_NV, ctypes.byref(value)) and value.value >= 0:
                cuda_id = value.value
        devices.append(EglDevice(
            index, extensions, cuda_id,
            text(handle, EGL_DRM_DEVICE_FILE_EXT) if "EGL_EXT_device_drm" in extensions else None,
            text(handle, EGL_DRM_RENDER_NODE_FILE_EXT) if "EGL_EXT_device_drm_render_node" in extensions else None))
    problem = None if any(d.cuda_id is not None for d in devices) else \
        "no device has EGL_NV_device_cuda: CUDA_VISIBLE_DEVICES cannot pick one"
    return EglDevices(tuple(devices), problem)


def visible_cuda_entries(text: str) -> list[str]:
    """CUDA_VISIBLE_DEVICES as CUDA reads it: the entries before the first invalid one."""
    entries = []
    for entry in (part.strip() for part in text.split(",")):
        if not _CUDA_ENTRY.fullmatch(entry):
            break
        entries.append(entry)
    return entries


def cuda_visible_device(devices: Sequence[EglDevice], cuda_visible: str) -> tuple[int, str] | None:
    """The EGL device that CUDA_VISIBLE_DEVICES = ``cuda_visible`` gives this process, and
    why; None where the driver does not say (no device has a CUDA number).

    EGL_CUDA_DEVICE_NV is a CUDA device number, and CUDA numbers the GPUs it sees from 0 in
    the order of CUDA_VISIBLE_DEVICES: the GPU given to this process (Ray gives each GPU
    actor one) is CUDA device 0. A driver that numbered every GPU of the machine instead
    would show more CUDA devices than the variable names; then its first entry's number is
    the one. Where the variable hides every GPU ("" or "-1"), Mesa's software device is
    chosen where there is one.
    """
    entries = visible_cuda_entries(cuda_visible)
    if not entries:
        software = [d for d in devices if d.software]
        if not software:
            return None
        return software[0].index, f"CUDA_VISIBLE_DEVICES={cuda_visible!r} hides every GPU"
    cuda = [d for d in devices if d.cuda_id is not None]
    if not cuda:
        return None
    if len(cuda) <= len(entries):
        wanted = 0
    elif entries[0].isdigit():
        wanted = int(entries[0])
    else:  # a UUID, and a driver that numbers every GPU: nothing to match it with
        return None
    for device in cuda:
        if device.cuda_id == wanted:
            return device.index, f"CUDA_VISIBLE_DEVICES={cuda_visible}: CUDA device {wanted}"
    return None
