"""Where a glTF file's nodes are: each node's world matrix, the product of the matrices
(``matrix``, or T·R·S from ``translation``, ``rotation``, ``scale``) from the scene's root
down, as trimesh places the file's meshes (fsgl.mesh.scene_parts). Cameras
(fsgl.gltf_cameras) and lights (fsgl.gltf_lights) are placed by them.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from fsgl.errors import FsglError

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


def placed_nodes(header: dict[str, Any]) -> Iterator[tuple[int, np.ndarray]]:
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
