"""Tiny glTF and OBJ files written byte by byte, so that what the file says (TEXCOORD_0,
factors, images) is known independently of trimesh's reader: the tests of
test_mesh_uv.py and test_textures.py check what fsgl makes of them."""

from __future__ import annotations

import base64
import io
import json
import struct
from pathlib import Path

import numpy as np
from PIL import Image

# A unit quad in the z = 0 plane, facing +z, the image upright on it: glTF's uv (0, 0) is
# the image's top-left corner, at the quad's top-left vertex (0, 1, 0).
QUAD_POSITIONS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
QUAD_UVS = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)  # glTF's: v down
QUAD_FACES = np.array([[0, 1, 2], [0, 2, 3]], np.uint16)
# 2x2 RGB, row 0 the top: red, green / blue, white.
CHECKER = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], np.uint8)


def png_bytes(pixels: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def _data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode()}"


def quad_gltf(path: Path, material: dict | None, images: list[np.ndarray] = (),
              uvs: np.ndarray | None = QUAD_UVS, samplers: list[dict] = (),
              texture_samplers: list[int | None] = (), uvs1: np.ndarray | None = None) -> Path:
    """A .gltf of the quad (with TEXCOORD_0 ``uvs`` unless None, TEXCOORD_1 ``uvs1`` where
    given) and ``material`` (glTF JSON; its textures' "index" i is image i, whose sampler is
    ``texture_samplers[i]`` where given), all in data URIs."""
    return quads_gltf(path, [material], images, uvs, samplers, texture_samplers, uvs1)


def quads_gltf(path: Path, materials: list[dict | None], images: list[np.ndarray] = (),
               uvs: np.ndarray | None = QUAD_UVS, samplers: list[dict] = (),
               texture_samplers: list[int | None] = (), uvs1: np.ndarray | None = None) -> Path:
    """quad_gltf with one node and mesh of the quad per material (node i "quad" for one,
    "quad<i>" for several; mesh i has material i, none where it is None). A .glb where
    ``path``'s suffix says so: the buffer in its BIN chunk, images in data URIs."""
    sets = [(name, a) for name, a in (("TEXCOORD_0", uvs), ("TEXCOORD_1", uvs1)) if a is not None]
    blobs = [QUAD_POSITIONS.tobytes(), QUAD_FACES.tobytes()] + [a.astype(np.float32).tobytes() for _, a in sets]
    views, offset = [], 0
    for blob in blobs:
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(blob)})
        offset += (len(blob) + 3) // 4 * 4
    data = b"".join(blob + b"\0" * ((4 - len(blob) % 4) % 4) for blob in blobs)
    accessors = [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                  "min": [0, 0, 0], "max": [1, 1, 0]},
                 {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}]
    attributes = {"POSITION": 0}
    for name, _ in sets:
        accessors.append({"bufferView": len(accessors), "componentType": 5126, "count": 4, "type": "VEC2"})
        attributes[name] = len(accessors) - 1
    glb = path.suffix.lower() == ".glb"
    buffer = {"byteLength": len(data)} if glb else {"uri": _data_uri(data, "application/octet-stream"),
                                                      "byteLength": len(data)}
    names = ["quad"] if len(materials) == 1 else [f"quad{i}" for i in range(len(materials))]
    meshes = [{"primitives": [{"attributes": attributes, "indices": 1, **({} if m is None else {"material": i})}]}
              for i, m in enumerate(materials)]
    gltf = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(len(materials)))}],
            "nodes": [{"mesh": i, "name": name} for i, name in enumerate(names)], "meshes": meshes,
            "buffers": [buffer], "bufferViews": views, "accessors": accessors}
    if any(m is not None for m in materials):
        gltf["materials"] = [m if m is not None else {} for m in materials]
    if images:
        gltf["images"] = [{"uri": _data_uri(png_bytes(p), "image/png")} for p in images]
        gltf["textures"] = [{"source": i} for i in range(len(images))]
        for texture, sampler in zip(gltf["textures"], texture_samplers):
            if sampler is not None:
                texture["sampler"] = sampler
    if samplers:
        gltf["samplers"] = list(samplers)
    if glb:
        path.write_bytes(glb_bytes(json.dumps(gltf).encode(), data))
    else:
        path.write_text(json.dumps(gltf))
    return path


def glb_bytes(json_data: bytes, binary: bytes) -> bytes:
    """A .glb: the 12-byte header, the JSON chunk (space-padded to 4 bytes), the BIN chunk."""
    json_data += b" " * ((4 - len(json_data) % 4) % 4)
    binary += b"\0" * ((4 - len(binary) % 4) % 4)
    chunks = (struct.pack("<II", len(json_data), 0x4E4F534A) + json_data
              + struct.pack("<II", len(binary), 0x004E4942) + binary)
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def quad_obj(folder: Path, mtl: str | None, image: np.ndarray | None = None) -> Path:
    """The quad as an OBJ (vt: v up from the image's bottom, OBJ's convention) with an MTL
    ``mtl`` (its material is "m") and ``image`` as tex.png beside it."""
    lines = ["mtllib quad.mtl"] if mtl is not None else []
    lines += [f"v {x:g} {y:g} {z:g}" for x, y, z in QUAD_POSITIONS]
    lines += [f"vt {u:g} {1 - v:g}" for u, v in QUAD_UVS]
    lines += ["usemtl m"] if mtl is not None else []
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in face) for face in QUAD_FACES]
    (folder / "quad.obj").write_text("\n".join(lines) + "\n")
    if mtl is not None:
        (folder / "quad.mtl").write_text(mtl)
    if image is not None:
        (folder / "tex.png").write_bytes(png_bytes(image))
    return folder / "quad.obj"
