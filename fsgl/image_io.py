"""Reading and writing images through OpenImageIO; outputs are written whole or not at all."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import OpenImageIO as oiio

from fsgl.atomic import check_writable_folder, write_atomically
from fsgl.errors import FsglError

LDR_SUFFIXES = {".png", ".jpg", ".jpeg"}
HDR_SUFFIXES = {".exr", ".hdr"}


class ImageReader:
    """An image file opened for reading, in bands of rows: a huge environment map need not
    be held whole as float32 (``with ImageReader(path) as image: image.rows(0, 16)``).

    Every read checks OpenImageIO's error state: a truncated or corrupt file can return
    partial pixels without failing, and reports it only there.
    """

    def __init__(self, path: Path) -> None:
        if not os.path.isfile(path):  # also False for names the OS cannot take
            raise FsglError(f"image file not found: {path}")
        inp = oiio.ImageInput.open(str(path))
        if inp is None:
            raise FsglError(f"cannot read image {path}: {_oiio_error()}")
        self.path, self._input = path, inp
        spec = inp.spec()
        self.width, self.height, self.channels = int(spec.width), int(spec.height), int(spec.nchannels)
        self.format_name: str = inp.format_name()
        self.pixel_type = str(spec.format)
        self.is_float = spec.format.basetype in (oiio.HALF, oiio.FLOAT, oiio.DOUBLE)
        self._origin = (int(spec.x), int(spec.y))
        self._tile_height = int(spec.tile_height) if spec.tile_width else 0
        # The file's primaries (rx ry gx gy bx by wx wy) as OpenImageIO reports them, None if
        # it names none: EXR's chromaticities; OpenImageIO 3.2 reports no Radiance PRIMARIES.
        self.chromaticities: object = spec.getattribute("chromaticities")

    def __enter__(self) -> "ImageReader":
        return self

    def __exit__(self, *exc: object) -> None:
        self._input.close()

    def rows(self, begin: int, end: int, channels: int | None = None) -> np.ndarray:
        """(end - begin, W, C) float32 of rows ``begin .. end - 1`` (0 = top), the first
        ``channels`` channels (default all)."""
        channels = self.channels if channels is None else min(channels, self.channels)
        x, y = self._origin
        if self._tile_height:  # tiled files are read in whole tile rows
            first = begin - begin % self._tile_height
            last = min(self.height, -(-end // self._tile_height) * self._tile_height)
            pixels = self._input.read_tiles(0, 0, x, x + self.width, y + first, y + last, 0, 1,
                                            0, channels, "float")
            if pixels is not None:
                pixels = np.asarray(pixels).reshape(last - first, self.width, channels)[begin - first:end - first]
        else:
            pixels = self._input.read_scanlines(0, 0, y + begin, y + end, 0, 0, channels, "float")
        if pixels is None or self._input.has_error:
            raise FsglError(f"cannot read image {self.path}: {_oiio_error(self._input)} "
                            f"(truncated or corrupt file?)")
        return np.asarray(pixels, dtype=np.float32).reshape(end - begin, self.width, channels)


def read_image(path: Path) -> np.ndarray:
    """(H, W, C) float32 pixels of any file OpenImageIO reads."""
    with ImageReader(path) as image:
        return image.rows(0, image.height)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """The standard sRGB curve's inverse, float32: what an sRGB texture's texel means."""
    return np.where(encoded <= 0.04045, encoded / 12.92, ((encoded + 0.055) / 1.055) ** 2.4).astype(np.float32)


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1 / 2.4) - 0.055)


def tonemap(hdr: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """Exposure in stops, then the sRGB transfer function, 8 bit (docs/conventions.md section 2)."""
    encoded = srgb_encode(hdr * np.float32(2.0 ** exposure))
    return np.round(encoded * 255.0).astype(np.uint8)


def check_channels_output(path: Path) -> None:
    """Refuse to write named extra channels (AOVs) into anything but an EXR: PNG, JPEG and
    HDR hold RGB only, and dropping the channels silently would lose what was asked for."""
    if path.suffix.lower() != ".exr":
        raise FsglError(f"{path}: AOVs are written only into EXR files; use an .exr output or drop the AOVs")


ALPHA_SUFFIXES = {".exr", ".png"}


def check_alpha_output(path: Path) -> None:
    """Refuse an RGBA image (a transparent background) for a format without alpha."""
    if path.suffix.lower() not in ALPHA_SUFFIXES:
        raise FsglError(f"{path}: a transparent background needs an output with alpha; use .exr or .png")


def write_image(path: Path, hdr: np.ndarray, exposure: float = 0.0,
                channels: Mapping[str, np.ndarray] | None = None) -> None:
    """EXR/HDR: linear float32 RGB; PNG/JPEG: tonemapped. Atomic: temp file, then rename.

    ``hdr`` RGB, or RGBA with premultiplied colour (a transparent background): EXR keeps it
    so (OpenEXR's convention), PNG stores the colour divided by alpha, tonemapped, and alpha
    in 8 bits (PNG's alpha is not premultiplied). ``channels`` (EXR only): channel name ->
    (H, W) array, written as float32 after R, G, B (the AOVs of fsgl/aovs.py: ``Z``,
    ``N.X``, ...; the coverage AOV ``A`` yields to the image's own alpha). OpenEXR keeps
    channels sorted by name; readers find them by name (OpenImageIO puts R, G, B, then Z first)."""
    suffix = path.suffix.lower()
    if suffix not in LDR_SUFFIXES | HDR_SUFFIXES:
        raise FsglError(f"{path}: unknown output format {suffix or '(none)'}; use .exr or .png")
    alpha = hdr.shape[-1] == 4
    if alpha:
        check_alpha_output(path)
    if channels:
        check_channels_output(path)
    check_writable_folder(path)
    names = ["R", "G", "B", "A"][:hdr.shape[-1]]
    pixels = np.ascontiguousarray(hdr[..., :len(names)], dtype=np.float32)
    extra = {name: plane for name, plane in (channels or {}).items() if name not in names}
    if extra:
        names += list(extra)
        pixels = np.ascontiguousarray(np.dstack([pixels, *(np.asarray(plane, np.float32)
                                                            for plane in extra.values())]))
    attributes = {}
    if suffix in LDR_SUFFIXES:
        if alpha:
            # Straight colour, and OpenImageIO told so: it would divide by alpha again.
            attributes["oiio:UnassociatedAlpha"] = 1
            coverage = pixels[..., 3:4]
            straight = np.divide(pixels[..., :3], coverage, out=np.zeros_like(pixels[..., :3]), where=coverage > 0)
            pixels = np.dstack([tonemap(straight, exposure), np.round(np.clip(coverage, 0, 1) * 255).astype(np.uint8)])
        else:
            pixels = tonemap(pixels, exposure)
        fmt = oiio.UINT8
    else:
        fmt = oiio.FLOAT

    write_pixels(path, pixels, fmt, names if extra or alpha else None, attributes)


def write_pixels(path: Path, pixels: np.ndarray, fmt: Any, names: list[str] | None = None,
                 attributes: Mapping[str, int] | None = None) -> None:
    """(H, W, C) ``pixels`` into ``path`` as OpenImageIO format ``fmt``, atomically (a temp
    file, then a rename); ``names`` the channels' names, ``attributes`` more of the spec's."""
    def write(tmp: Path) -> None:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise FsglError(f"cannot write {path}: {_oiio_error()}")
        spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
        if names:
            spec.channelnames = tuple(names)
        for name, value in (attributes or {}).items():
            spec.attribute(name, value)
        spec.attribute("DateTime", "")  # no time stamp: the same image gives the same bytes
        spec.attribute("Software", "fsgl")
        if fmt == oiio.FLOAT and path.suffix.lower() == ".exr":
            spec.attribute("compression", "zip")
        # A failed write (a full disk) can leave write_image returning True with only the
        # error state set (PNG), and close can fail too: all three are checked.
        ok = out.open(str(tmp), spec) and out.write_image(pixels) and not out.has_error
        ok = out.close() and ok and not out.has_error
        if not ok:
            raise FsglError(f"cannot write {path}: {_oiio_error(out).replace(str(tmp), str(path))}")

    write_atomically(path, write)


def _oiio_error(obj: object | None = None) -> str:
    try:
        message = obj.geterror() if obj is not None and hasattr(obj, "geterror") else ""
        message = message or oiio.geterror()
    except UnicodeDecodeError:  # the message quotes damaged bytes of the file
        return "damaged file (the reader's message is not text)"
    # The first line: a failing write repeats one line per buffer it could not write.
    first = next((line for line in message.splitlines() if line.strip()), "")
    return " ".join(first.split()) or "unknown error"
