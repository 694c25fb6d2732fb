"""Texture images: read from files (OpenImageIO) or from what trimesh read (PIL), written
back for --save-scene, and the limits on their size (docs/conventions.md, "Materials").

The G-buffer pass uploads every texture at its precision with a full mip chain
(``Texture.nbytes``, fsgl/passes/gbuffer_materials.py); ``check_texture_memory`` refuses a
scene whose distinct textures would not fit the device (its side limit, the memory budget),
before anything is uploaded.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, Collection, Iterable

import numpy as np
import OpenImageIO as oiio

from fsgl.errors import FsglError
from fsgl.image_io import _oiio_error, write_pixels
from fsgl.materials.material import Material, Texture

# All of a scene's textures together, as uploaded (+ mips): 2 GiB leaves most of an 8 GiB
# card to the G-buffer and the lighting pass (a software driver: its share of host memory).
MAX_TEXTURE_BYTES = 2 << 30
# The largest side any current driver takes (NVIDIA's 32768), checked as a file is read so
# that a huge image is refused before it is decoded; the device's own GL_MAX_TEXTURE_SIZE
# (llvmpipe 16384) is checked before upload.
MAX_TEXTURE_SIDE = 32768
# Alpha as the file stores it: OpenImageIO would premultiply a PNG's colour by it (glTF's
# alpha is straight, and colour under alpha 0 must survive a --save-scene round trip).
_UNASSOCIATED = oiio.ImageSpec()
_UNASSOCIATED.attribute("oiio:UnassociatedAlpha", 1)
# The pixel types a texture keeps, by OpenImageIO base type; anything else is read as float.
_READ_TYPES = {oiio.UINT8: (np.uint8, "uint8"), oiio.UINT16: (np.uint16, "uint16")}


def read_texture(path: Path, wrap: tuple[str, str] = ("repeat", "repeat")) -> Texture:
    """The image in ``path`` (any format OpenImageIO reads: PNG, JPEG, EXR, ...) as a
    Texture: uint8 or uint16 as the file stores them, else float32; its first 4 channels."""
    path = Path(path)
    if not os.path.isfile(path):
        raise FsglError(f"texture file not found: {path}")
    inp = oiio.ImageInput.open(str(path), _UNASSOCIATED)
    if inp is None:
        raise FsglError(f"cannot read texture {path}: {_oiio_error()}")
    try:
        spec = inp.spec()
        width, height, channels = int(spec.width), int(spec.height), min(int(spec.nchannels), 4)
        _check_side(width, height, str(path))
        dtype, name = _READ_TYPES.get(spec.format.basetype, (np.float32, "float"))
        pixels = inp.read_image(0, 0, 0, channels, name)
        if pixels is None or inp.has_error:
            raise FsglError(f"cannot read texture {path}: {_oiio_error(inp)} (truncated or corrupt file?)")
    finally:
        inp.close()
    pixels = np.asarray(pixels, dtype=dtype).reshape(height, width, channels)
    return Texture(np.ascontiguousarray(pixels), source=path, wrap=wrap)


def texture_from_pil(image: Any, what: str, source: Path | None = None) -> Texture:
    """A Texture of a PIL image (what trimesh gives for a glTF's or an OBJ's textures):
    8-bit modes as uint8, 16-bit as uint16, float as float32; palettes expanded."""
    mode = image.mode
    if mode == "P":
        image = image.convert("RGBA" if "transparency" in image.info else "RGB")
    elif mode in ("1", "CMYK", "YCbCr", "LAB", "HSV", "PA", "La", "RGBa", "RGBX"):
        image = image.convert("RGBA" if "A" in mode or "a" in mode else "RGB")
    try:
        pixels = np.asarray(image)
    except Exception as exc:  # PIL decodes lazily: a damaged image fails only here
        raise FsglError(f"{what}: cannot decode the texture image: {' '.join(str(exc).split())}") from None
    if pixels.dtype == np.bool_:
        pixels = pixels.astype(np.uint8) * 255
    elif pixels.dtype.kind in "iu" and pixels.dtype != np.uint8:
        pixels = np.clip(pixels, 0, 65535).astype(np.uint16)  # modes I;16 and I
    elif pixels.dtype.kind == "f":
        pixels = pixels.astype(np.float32)
    if pixels.ndim == 3:
        pixels = pixels[..., :4]
    if pixels.ndim >= 2:
        _check_side(pixels.shape[1], pixels.shape[0], what)
    return Texture(np.ascontiguousarray(pixels), source=source)


def write_texture(path: Path, texture: Texture) -> None:
    """``texture`` into ``path`` losslessly, atomically: 8- or 16-bit PNG, or a float EXR
    (the suffix must suit the pixels: texture_suffix)."""
    pixels = np.ascontiguousarray(texture.pixels)
    fmt = {np.dtype(np.uint8): oiio.UINT8, np.dtype(np.uint16): oiio.UINT16}.get(pixels.dtype, oiio.FLOAT)
    if fmt == oiio.FLOAT:
        pixels = pixels.astype(np.float32)

    # oiio:UnassociatedAlpha: the pixels as they are, not un-premultiplied.
    write_pixels(path, pixels, fmt, attributes={"oiio:UnassociatedAlpha": 1})


def texture_suffix(texture: Texture) -> str:
    """The file type write_texture keeps ``texture`` exactly in: PNG (8/16 bit) or EXR."""
    return ".png" if texture.pixels.dtype in (np.uint8, np.uint16) else ".exr"


def without_unusable_textures(material: Material, uv_sets: Collection[int], what: str) -> Material:
    """``material`` as it can be drawn on a mesh of texture coordinate sets ``uv_sets``
    (Mesh.uv_sets): a texture that reads a set the mesh lacks is dropped, with a warning."""
    unusable = [f.name for f in fields(material)
                if isinstance(getattr(material, f.name), Texture) and getattr(material, f.name).uv_set not in uv_sets]
    if not unusable:
        return material
    sets = {getattr(material, name).uv_set for name in unusable}
    lacking = "texture coordinates" if not uv_sets else f"texture coordinate set {' or '.join(map(str, sorted(sets)))}"
    warnings.warn(f"{what}: the mesh has no {lacking}; {', '.join(unusable)} dropped", stacklevel=2)
    return replace(material, **{name: None for name in unusable})


def distinct_textures(objects: Iterable[Any]) -> list[Texture]:
    """The textures of the objects' materials (``bsdf.gpu_textures()``), each once (by identity)."""
    seen: dict[int, Texture] = {}
    for obj in objects:
        for texture in obj.bsdf.gpu_textures().values():
            seen.setdefault(id(texture), texture)
    return list(seen.values())


def check_texture_memory(objects: Iterable[Any], limit: int = MAX_TEXTURE_BYTES,
                         side: int = MAX_TEXTURE_SIDE, where: str = "") -> int:
    """The bytes the objects' distinct textures take on the GPU (Texture.nbytes); a one-line
    FsglError past ``limit`` or where one is larger than ``side`` (the device's
    GL_MAX_TEXTURE_SIZE), naming the texture and its size; ``where``: whose limits they are."""
    textures = distinct_textures(objects)
    for texture in textures:
        _check_side(texture.pixels.shape[1], texture.pixels.shape[0], str(texture.source or "a texture"), side, where)
    total = sum(texture.nbytes for texture in textures)
    if total > limit:
        raise FsglError(f"the scene's {len(textures)} textures need {_gib(total)} of GPU memory "
                        f"(at their precision, with mipmaps), more than the limit of {_gib(limit)}"
                        f"{where}; use smaller or fewer texture images")
    return total


def _check_side(width: int, height: int, what: str, side: int = MAX_TEXTURE_SIDE, where: str = "") -> None:
    if max(width, height) > side:
        raise FsglError(f"texture {what}: {width}x{height} pixels, larger than the {side}x{side} a texture "
                        f"may be{where}; scale it down")


def _gib(n: int) -> str:
    return f"{n / (1 << 30):.2f} GiB"
