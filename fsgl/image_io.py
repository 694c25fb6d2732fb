"""Reading and writing images through OpenImageIO; outputs are written whole or not at all."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from fsgl.atomic import check_writable_folder, write_atomically
from fsgl.errors import FsglError

LDR_SUFFIXES = {".png", ".jpg", ".jpeg"}
HDR_SUFFIXES = {".exr", ".hdr"}


def read_image(path: Path) -> np.ndarray:
    """(H, W, C) float32 pixels of any file OpenImageIO reads."""
    if not path.is_file():
        raise FsglError(f"image file not found: {path}")
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise FsglError(f"cannot read image {path}: {_oiio_error()}")
    try:
        pixels = inp.read_image(0, 0, 0, inp.spec().nchannels, "float")
        if pixels is None or inp.has_error:
            raise FsglError(f"cannot read image {path}: {_oiio_error(inp)}")
        return np.asarray(pixels, dtype=np.float32).reshape(inp.spec().height, inp.spec().width, -1)
    finally:
        inp.close()


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1 / 2.4) - 0.055)


def tonemap(hdr: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """Exposure in stops, then the sRGB transfer function, 8 bit (design.md section 2)."""
    encoded = srgb_encode(hdr * np.float32(2.0 ** exposure))
    return np.round(encoded * 255.0).astype(np.uint8)


def write_image(path: Path, hdr: np.ndarray, exposure: float = 0.0) -> None:
    """EXR/HDR: linear float32 RGB; PNG/JPEG: tonemapped. Atomic: temp file, then rename."""
    suffix = path.suffix.lower()
    if suffix not in LDR_SUFFIXES | HDR_SUFFIXES:
        raise FsglError(f"{path}: unknown output format {suffix or '(none)'}; use .exr or .png")
    check_writable_folder(path)
    pixels = np.ascontiguousarray(hdr[..., :3], dtype=np.float32)
    if suffix in LDR_SUFFIXES:
        pixels, fmt = tonemap(pixels, exposure), oiio.UINT8
    else:
        fmt = oiio.FLOAT

    def write(tmp: Path) -> None:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise FsglError(f"cannot write {path}: {_oiio_error()}")
        spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 3, fmt)
        spec.attribute("DateTime", "")  # no time stamp: the same render gives the same bytes
        spec.attribute("Software", "fsgl")
        if suffix == ".exr":
            spec.attribute("compression", "zip")
        ok = out.open(str(tmp), spec) and out.write_image(pixels)
        out.close()
        if not ok:
            raise FsglError(f"cannot write {path}: {_oiio_error(out)}")

    write_atomically(path, write)


def _oiio_error(obj: object | None = None) -> str:
    message = obj.geterror() if obj is not None and hasattr(obj, "geterror") else ""
    message = message or oiio.geterror()
    return " ".join(message.split()) or "unknown error"
