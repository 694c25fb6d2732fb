"""save_scene: a Scene written as a TOML scene file (docs/conventions.md 5) that loads back.

An object whose mesh a file holds whole (SceneObject.source) refers to that file; any
other mesh (made in memory, one node of a glTF) is written beside the scene file as PLY,
with its texture coordinates (tangents are recomputed on loading, deterministically).
An object matrix is written as translate, rotate_deg and scale where it is one, else the
mesh is written already placed. A material is written as its kind's keys (every value:
the scene loads back the same); a texture read from a file refers to it, any other (a
glb's) is written beside the scene file, losslessly (fsgl.materials.textures.write_texture).
Paths inside the scene file's folder are relative, others absolute.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Sequence

import numpy as np

from fsgl.atomic import check_writable_folder, write_atomically
from fsgl.errors import FsglError
from fsgl.image_io import srgb_encode
from fsgl.lights import Light
from fsgl.materials import Material, Texture
from fsgl.materials.material import IDENTITY_TRANSFORM
from fsgl.materials.textures import texture_suffix, write_texture
from fsgl.mesh import PLY_UV_NAMES, Mesh
from fsgl.scene import MATERIAL_KEYS, SCENE_SUFFIX, Scene, SceneObject, object_matrix

Placement = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
IDENTITY: Placement = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def save_scene(scene: Scene, path: str | Path) -> list[Path]:
    """Write ``scene`` to ``path`` (.toml) and the meshes and textures it needs beside it;
    the files written.

    The mesh and texture files are written first, so the scene file never names a missing one.
    """
    path = Path(path)
    if path.suffix.lower() != SCENE_SUFFIX:
        raise FsglError(f"{path}: a scene is saved as {SCENE_SUFFIX}")
    folder = Path(os.path.abspath(check_writable_folder(path)))
    lines = ["# A fsgl scene (docs/conventions.md 5): edit it and render it with `fsgl render`.", "",
             "[camera]"]
    lines += [f"{key} = {_value(value)}" for key, value in scene.camera.as_dict().items()]
    lines += ["", "[environment]"]
    env = scene.environment
    if env.path is not None:
        lines.append(f"path = {_string(_path_text(Path(env.path), folder))}")
    else:
        lines.append(f"constant = {_numbers(env.constant)}")
    lines += [f"rotation_deg = {_number(env.rotation_deg)}", f"scale = {_number(env.scale)}"]

    meshes: dict[Path, Mesh] = {}
    # By identity: a shared image is written once. (file, the texture to write there or None)
    textures: dict[int, tuple[Path, Texture | None]] = {}
    for obj in scene.objects:
        placement = _placement(obj.matrix)
        if obj.source is not None and placement is not None:
            mesh_file = Path(os.path.abspath(obj.source))
        else:
            mesh = obj.mesh if placement is not None else obj.world_mesh()
            placement = placement or IDENTITY
            mesh_file = _free_name(folder, f"{path.stem}.{_file_stem(obj.name)}", ".ply", _taken(meshes, textures))
            meshes[mesh_file] = mesh
        translate, rotate_deg, scale = placement
        name = obj.name if obj.name.isprintable() else _file_stem(obj.name)  # for messages only
        lines += ["", "[[object]]", f"name = {_string(name)}",
                  f"mesh = {_string(_path_text(mesh_file, folder))}",
                  f"translate = {_numbers(translate)}", f"rotate_deg = {_numbers(rotate_deg)}",
                  f"scale = {_number(scale[0]) if len(set(scale)) == 1 else _numbers(scale)}"]
        lines += ["backdrop = true"] if obj.backdrop else []
        lines += ["double_sided = false"] if not obj.double_sided else []
        lines += _material_lines(obj, folder, path.stem, meshes, textures)
    for light in scene.lights:
        lines += ["", *_light_lines(light)]
    text = "\n".join(lines) + "\n"
    for mesh_file, mesh in meshes.items():
        data = _ply_bytes(mesh)
        write_atomically(mesh_file, lambda tmp: tmp.write_bytes(data))
    to_write = {file: texture for file, texture in textures.values() if texture is not None}
    for file, texture in to_write.items():
        write_texture(file, texture)
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return [*meshes, *to_write, path]


def _light_lines(light: Light) -> list[str]:
    """A light as a [[light]] table: every key that means something for its kind."""
    name = light.name if light.name.isprintable() else _file_stem(light.name)
    lines = ["[[light]]", f"type = {_string(light.kind)}", f"name = {_string(name)}",
             f"color = {_numbers(light.color)}", f"intensity = {_number(light.intensity)}"]
    lines += [f"position = {_numbers(light.position)}"] if light.kind != "directional" else []
    lines += [f"direction = {_numbers(light.direction)}"] if light.kind != "point" else []
    lines += [f"range = {_number(light.range)}"] if light.range is not None and light.kind != "directional" else []
    if light.kind == "spot":
        lines += [f"inner_cone_deg = {_number(light.inner_cone_deg)}",
                  f"outer_cone_deg = {_number(light.outer_cone_deg)}"]
    return lines


def _material_lines(obj: SceneObject, folder: Path, stem: str, meshes: dict[Path, Mesh],
                    textures: dict[int, tuple[Path, Texture | None]]) -> list[str]:
    """The object's material as [[object]] keys: ``albedo`` alone where it has none, else
    ``material`` and every key of its kind (MATERIAL_KEYS)."""
    material: Material | None = obj.material
    if material is None:
        return [f"albedo = {_numbers(obj.albedo)}"]
    lines = [f"material = {_string(material.kind)}"]
    for key in MATERIAL_KEYS[material.kind]:
        value = getattr(material, key)
        if isinstance(value, Texture):
            slot = key.removesuffix("_texture")
            value_text = _texture_value(value, folder, f"{stem}.{_file_stem(obj.name)}.{slot}", meshes, textures)
            lines.append(f"{key} = {value_text}")
        elif isinstance(value, str):
            lines.append(f"{key} = {_string(value)}")
        elif value is not None:
            lines.append(f"{key} = {_number(value) if isinstance(value, float) else _numbers(value)}")
    return lines


def _texture_value(texture: Texture, folder: Path, stem: str, meshes: dict[Path, Mesh],
                   textures: dict[int, tuple[Path, Texture | None]]) -> str:
    """A texture key's value: its file, and its wrap modes where they are not the default.

    A texture with a source file refers to it; any other (a glb's, or its file gone) gets
    ``folder/stem.png`` (or .exr), entered in ``textures`` to be written."""
    if id(texture) not in textures:
        source = Path(os.path.abspath(texture.source)) if texture.source is not None else None
        if source is not None and source.is_file():
            textures[id(texture)] = (source, None)
        else:
            file = _free_name(folder, stem, texture_suffix(texture), _taken(meshes, textures))
            textures[id(texture)] = (file, texture)
    file_text = _string(_path_text(textures[id(texture)][0], folder))
    if tuple(texture.wrap) == ("repeat", "repeat") and texture.transform == IDENTITY_TRANSFORM and texture.uv_set == 0:
        return file_text
    parts = [f"path = {file_text}", f"wrap = [{', '.join(_string(mode) for mode in texture.wrap)}]"]
    if texture.transform != IDENTITY_TRANSFORM:
        offset_u, offset_v, rotation, scale_u, scale_v = texture.transform
        parts.append(f"transform = {{offset = {_numbers((offset_u, offset_v))}, rotation = {_number(rotation)}, "
                     f"scale = {_numbers((scale_u, scale_v))}}}")
    if texture.uv_set != 0:
        parts.append(f"uv_set = {texture.uv_set}")
    return f"{{{', '.join(parts)}}}"


def _taken(meshes: dict[Path, Mesh], textures: dict[int, tuple[Path, Texture | None]]) -> set[Path]:
    return set(meshes) | {file for file, _ in textures.values()}


def _placement(matrix: np.ndarray) -> Placement | None:
    """(translate, rotate_deg, scale) with object_matrix(...) = ``matrix``, or None where
    the matrix is no such product (a shear)."""
    m = np.asarray(matrix, dtype=np.float64)
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        return None
    linear = m[:3, :3]
    scale = np.linalg.norm(linear, axis=0)  # the columns of R·S are the scaled axes
    if np.linalg.det(linear) < 0:
        scale[0] = -scale[0]  # a mirror: x takes it
    r = linear / scale
    # R = Rz·Ry·Rx: R[2, 0] = -sin(y); x and z from the last row and the first column.
    y = math.asin(float(np.clip(-r[2, 0], -1.0, 1.0)))
    if abs(r[2, 0]) < 1.0 - 1e-12:
        x, z = math.atan2(r[2, 1], r[2, 2]), math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: only x - z or x + z is defined; z = 0
        x, z = math.atan2(-r[1, 2], r[1, 1]), 0.0
    # + 0.0 turns the -0.0 of a zero angle into 0.0.
    angles = tuple(math.degrees(a) + 0.0 for a in (x, y, z))
    translate = tuple(float(t) for t in m[:3, 3])
    scales = tuple(float(s) for s in scale)
    rebuilt = object_matrix(translate, angles, scales)
    if not np.allclose(rebuilt, m, rtol=0.0, atol=1e-9 * max(1.0, float(np.abs(m).max()))):
        return None
    return translate, angles, scales  # type: ignore[return-value]


def _ply_bytes(mesh: Mesh) -> bytes:
    """Binary PLY with the mesh's own normals (the loader keeps a file's normals) and its
    texture coordinates as float64 s, t in trimesh's convention (t = 1 - v: fsgl.mesh
    flips them back exactly; float64 holds 1 - v of a float32 v exactly)."""
    if mesh.colors is not None or mesh.uvs1 is not None:
        return _columns_ply_bytes(mesh)
    import trimesh  # here, not at the top: it takes a second to import
    geometry = trimesh.Trimesh(mesh.vertices, mesh.faces, vertex_normals=mesh.normals, process=False)
    if mesh.uvs is not None:
        geometry.visual = trimesh.visual.TextureVisuals(uv=_trimesh_uvs(mesh.uvs))
    return trimesh.exchange.ply.export_ply(geometry, encoding="binary", vertex_normal=True)


def _trimesh_uvs(uvs: np.ndarray) -> np.ndarray:
    uv = uvs.astype(np.float64)
    return np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])


def _columns_ply_bytes(mesh: Mesh) -> bytes:
    """_ply_bytes with vertex colours, as 8-bit sRGB red, green, blue, alpha (what PLY
    readers take; fsgl.mesh reads them back sRGB-decoded, to within 8 bits), and a second
    texture coordinate set as s1, t1 (PLY has no name for one; fsgl.mesh reads these)."""
    columns: list[tuple[str, str, np.ndarray]] = [
        *((name, "<f4", mesh.vertices[:, k]) for k, name in enumerate("xyz")),
        *((name, "<f4", mesh.normals[:, k]) for k, name in enumerate(("nx", "ny", "nz")))]
    for uvs, (s, t) in ((mesh.uvs, PLY_UV_NAMES[0]), (mesh.uvs1, PLY_UV_NAMES[1])):
        if uvs is not None:
            uv = _trimesh_uvs(uvs)
            columns += [(s, "<f8", uv[:, 0]), (t, "<f8", uv[:, 1])]
    if mesh.colors is not None:
        encoded = np.column_stack([srgb_encode(mesh.colors[:, :3]), np.clip(mesh.colors[:, 3], 0, 1)])
        codes = np.round(encoded * 255).astype(np.uint8)
        columns += [(name, "u1", codes[:, k]) for k, name in enumerate(("red", "green", "blue", "alpha"))]
    vertices = np.empty(len(mesh.vertices), dtype=[(name, kind) for name, kind, _ in columns])
    for name, _, values in columns:
        vertices[name] = values
    faces = np.empty(len(mesh.faces), dtype=[("count", "u1"), ("indices", "<i4", (3,))])
    faces["count"], faces["indices"] = 3, mesh.faces
    types = {"<f4": "float", "<f8": "double", "u1": "uchar"}
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(vertices)}",
              *(f"property {types[kind]} {name}" for name, kind, _ in columns),
              f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    return ("\n".join(header) + "\n").encode("ascii") + vertices.tobytes() + faces.tobytes()


def _free_name(folder: Path, stem: str, suffix: str, taken: set[Path]) -> Path:
    """``folder/stem.suffix``, or ``stem-2.suffix``, ``stem-3.suffix``... when this save took it."""
    candidate, n = folder / f"{stem}{suffix}", 1
    while candidate in taken:
        n += 1
        candidate = folder / f"{stem}-{n}{suffix}"
    return candidate


def _file_stem(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_") or "object"


def _path_text(file: Path, folder: Path) -> str:
    """``file`` relative to ``folder`` where it lies inside it, else absolute."""
    absolute = Path(os.path.abspath(file))
    try:
        return absolute.relative_to(folder).as_posix()
    except ValueError:
        return absolute.as_posix()


def _string(text: str) -> str:
    """A TOML basic string. Printable text only: the loader takes no other file names."""
    if not text.isprintable():
        raise FsglError(f"cannot save the scene: {text!r} is not printable text")
    return json.dumps(text, ensure_ascii=False)  # printable: only " and \ are escaped


def _number(value: float) -> str:
    number = float(value)
    if not math.isfinite(number):
        raise FsglError(f"cannot save the scene: {value} is not a finite number")
    return repr(number)  # the shortest text that reads back as the same float


def _value(value: list[float] | str | int | float) -> str:
    """One of Camera.as_dict's values as TOML: a list of numbers, a string, an integer (pixels)
    or a number."""
    if isinstance(value, list):
        return _numbers(value)
    if isinstance(value, str):
        return _string(value)
    return str(value) if isinstance(value, int) and not isinstance(value, bool) else _number(value)


def _numbers(values: Sequence[float] | None) -> str:
    return "[" + ", ".join(_number(v) for v in values or ()) + "]"
