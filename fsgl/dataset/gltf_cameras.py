"""The perspective cameras of a glTF file, placed in fsgl's world.

A glTF camera looks along its node's -Z with +Y up (glTF 2.0, 3.10); its node's world
matrix is the product of the matrices (``matrix``, or T·R·S from ``translation``,
``rotation``, ``scale``) from the scene's root down, as trimesh places the file's meshes
(fsgl.mesh.scene_parts). The model's up turn (fsgl.model.up_rotation) then applies to both.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from fsgl.errors import FsglError
from fsgl.gltf_json import read_json
from fsgl.model import up_rotation
from fsgl.scene import Camera

MAX_DEPTH = 256  # a node tree deeper than this is a cycle or a broken file


def node_matrix(node: dict[str, Any]) -> np.ndarray:
    """A node's local 4x4: its ``matrix`` (column-major) or T·R·S."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    x, y, z, w = (float(v) for v in node.get("rotation", (0.0, 0.0, 0.0, 1.0)))
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    matrix = np.eye(4)
    matrix[:3, :3] = rotation * np.asarray(node.get("scale", (1.0, 1.0, 1.0)), dtype=np.float64)
    matrix[:3, 3] = node.get("translation", (0.0, 0.0, 0.0))
    return matrix


def _placed_nodes(header: dict[str, Any]) -> Iterator[tuple[int, np.ndarray]]:
    """(node index, world matrix) of every node of the file's scene, depth first."""
    nodes = header.get("nodes", [])
    scenes = header.get("scenes", [])
    scene = scenes[header.get("scene", 0)] if scenes else {"nodes": range(len(nodes))}
    stack = [(int(index), np.eye(4), 0) for index in reversed(list(scene.get("nodes", [])))]
    while stack:
        index, parent, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise FsglError("the node tree is deeper than 256 levels (a cycle?)")
        world = parent @ node_matrix(nodes[index])
        yield index, world
        stack.extend((int(child), world, depth + 1) for child in reversed(nodes[index].get("children", [])))


def gltf_cameras(path: Path, up: str, height: int) -> list[Camera]:
    """The file's perspective cameras, in the order of its scene's nodes, each for an image
    ``height`` pixels high and as wide as its aspectRatio says (else square); an
    orthographic camera is left out with a warning. One-line FsglError where the file has
    no perspective camera or its JSON cannot be read."""
    header = read_json(path)
    if header is None:
        raise FsglError(f"{path}: cannot read its glTF JSON for its cameras")
    turn = np.eye(4)
    turn[:3, :3] = up_rotation(up)
    cameras = []
    try:
        definitions = header.get("cameras", [])
        for index, world in _placed_nodes(header):
            node = header["nodes"][index]
            if "camera" not in node:
                continue
            definition = definitions[int(node["camera"])]
            if definition.get("type") != "perspective":
                warnings.warn(f"{path}: camera {node['camera']} is {definition.get('type')}; fsgl renders "
                              f"perspective cameras only, it is left out")
                continue
            perspective = definition["perspective"]
            aspect = float(perspective.get("aspectRatio", 1.0))
            placed = turn @ world
            eye = placed[:3, 3]
            forward, image_up = -placed[:3, 2], placed[:3, 1]
            cameras.append(Camera(tuple(eye), tuple(eye + forward / np.linalg.norm(forward)), tuple(image_up),
                                  math.degrees(float(perspective["yfov"])), max(1, round(height * aspect)), height))
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        raise FsglError(f"{path}: a camera or node is malformed ({type(exc).__name__}: {exc})") from None
    if not cameras:
        raise FsglError(f"{path}: the file has no perspective camera")
    return cameras
