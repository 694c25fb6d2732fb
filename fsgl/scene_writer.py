"""save_scene: a Scene written as a TOML scene file (docs/conventions.md 5) that loads back.

An object whose mesh a file holds whole (SceneObject.source) refers to that file; any
other mesh (made in memory, one node of a glTF) is written beside the scene file as PLY.
An object matrix is written as translate, rotate_deg and scale where it is one, else the
mesh is written already placed. Paths inside the scene file's folder are relative, others
absolute.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Sequence

import numpy as np
import trimesh

from fsgl.atomic import check_writable_folder, write_atomically
from fsgl.errors import FsglError
from fsgl.mesh import Mesh
from fsgl.scene import SCENE_SUFFIX, Scene, object_matrix

Placement = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
IDENTITY: Placement = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def save_scene(scene: Scene, path: str | Path) -> list[Path]:
    """Write ``scene`` to ``path`` (.toml) and the meshes it needs beside it; the files written.

    The mesh files are written first, so the scene file never names a missing one.
    """
    path = Path(path)
    if path.suffix.lower() != SCENE_SUFFIX:
        raise FsglError(f"{path}: a scene is saved as {SCENE_SUFFIX}")
    folder = Path(os.path.abspath(check_writable_folder(path)))
    lines = ["# A fsgl scene (docs/conventions.md 5): edit it and render it with `fsgl render`.", "",
             "[camera]"]
    camera = scene.camera
    lines += [f"eye = {_numbers(camera.eye)}", f"target = {_numbers(camera.target)}",
              f"up = {_numbers(camera.up)}", f"fov_y = {_number(camera.fov_y)}",
              f"width = {int(camera.width)}", f"height = {int(camera.height)}", "", "[environment]"]
    env = scene.environment
    if env.path is not None:
        lines.append(f"path = {_string(_path_text(Path(env.path), folder))}")
    else:
        lines.append(f"constant = {_numbers(env.constant)}")
    lines += [f"rotation_deg = {_number(env.rotation_deg)}", f"scale = {_number(env.scale)}"]

    meshes: dict[Path, Mesh] = {}
    for obj in scene.objects:
        placement = _placement(obj.matrix)
        if obj.source is not None and placement is not None:
            mesh_file = Path(os.path.abspath(obj.source))
        else:
            mesh = obj.mesh if placement is not None else obj.world_mesh()
            placement = placement or IDENTITY
            mesh_file = _free_name(folder, f"{path.stem}.{_file_stem(obj.name)}", meshes)
            meshes[mesh_file] = mesh
        translate, rotate_deg, scale = placement
        name = obj.name if obj.name.isprintable() else _file_stem(obj.name)  # for messages only
        lines += ["", "[[object]]", f"name = {_string(name)}",
                  f"mesh = {_string(_path_text(mesh_file, folder))}",
                  f"translate = {_numbers(translate)}", f"rotate_deg = {_numbers(rotate_deg)}",
                  f"scale = {_number(scale[0]) if len(set(scale)) == 1 else _numbers(scale)}",
                  f"albedo = {_numbers(obj.albedo)}"]
    text = "\n".join(lines) + "\n"
    for mesh_file, mesh in meshes.items():
        data = _ply_bytes(mesh)
        write_atomically(mesh_file, lambda tmp: tmp.write_bytes(data))
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return [*meshes, path]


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
    """Binary PLY with the mesh's own normals (the loader keeps a file's normals)."""
    geometry = trimesh.Trimesh(mesh.vertices, mesh.faces, vertex_normals=mesh.normals, process=False)
    return trimesh.exchange.ply.export_ply(geometry, encoding="binary", vertex_normal=True)


def _free_name(folder: Path, stem: str, taken: dict[Path, Mesh]) -> Path:
    """``folder/stem.ply``, or ``stem-2.ply``, ``stem-3.ply``... when this save took it."""
    candidate, n = folder / f"{stem}.ply", 1
    while candidate in taken:
        n += 1
        candidate = folder / f"{stem}-{n}.ply"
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


def _numbers(values: Sequence[float] | None) -> str:
    return "[" + ", ".join(_number(v) for v in values or ()) + "]"
