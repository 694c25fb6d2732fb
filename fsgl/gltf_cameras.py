"""The perspective cameras of a glTF file, placed in fsgl's world.

A glTF camera looks along its node's -Z with +Y up (glTF 2.0, 3.10), placed by its node's
world matrix (fsgl.gltf_nodes); the model's up turn (fsgl.model.up_rotation) then turns it
as it turns the meshes.
`fsgl render model.glb --camera N|NAME`, a batch job's `camera` and a data set's `gltf`
camera set use them.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fsgl.errors import FsglError
from fsgl.gltf_json import read_json
from fsgl.gltf_nodes import placed_nodes
from fsgl.scene import Camera

DEFAULT_HEIGHT = Camera().height  # a glTF camera's image height where none is given


@dataclass(frozen=True)
class GltfCamera:
    """A placed perspective camera of a glTF file: its name (the camera's, else its node's,
    else ``camera<N>``), its view, and its aspect ratio (None where the file leaves it out)."""

    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_y: float
    aspect: float | None

    def camera(self, width: int | None = None, height: int | None = None) -> Camera:
        """The camera for a ``width`` x ``height`` image: a side left out follows the
        file's aspect ratio (square without one), both left out: DEFAULT_HEIGHT high."""
        aspect = self.aspect or 1.0
        if width is None:
            height = height or DEFAULT_HEIGHT
            width = max(1, round(height * aspect))
        elif height is None:
            height = max(1, round(width / aspect))
        return Camera(self.eye, self.target, self.up, self.fov_y, width, height)


def gltf_cameras(path: Path, turn: np.ndarray) -> list[GltfCamera]:
    """The file's perspective cameras in the order of its scene's nodes, placed and then
    turned by the 3x3 ``turn`` (the model's up rotation); an orthographic camera is left out
    with a warning. A one-line FsglError where its JSON cannot be read or a camera is malformed."""
    header = read_json(path)
    if header is None:
        raise FsglError(f"{path}: cannot read its glTF JSON for its cameras")
    placing = np.eye(4)
    placing[:3, :3] = turn
    cameras = []
    try:
        definitions = header.get("cameras", [])
        for index, world in placed_nodes(header):
            node = header["nodes"][index]
            if "camera" not in node:
                continue
            number = int(node["camera"])
            definition = definitions[number]
            if definition.get("type") != "perspective":
                warnings.warn(f"{path}: camera {number} is {definition.get('type')}; fsgl renders "
                              f"perspective cameras only, it is left out")
                continue
            perspective = definition["perspective"]
            placed = placing @ world
            eye, forward, image_up = placed[:3, 3], -placed[:3, 2], placed[:3, 1]
            name = definition.get("name") or node.get("name") or f"camera{number}"
            aspect = perspective.get("aspectRatio")
            cameras.append(GltfCamera(str(name), _vec(eye), _vec(eye + forward / np.linalg.norm(forward)),
                                      _vec(image_up), math.degrees(float(perspective["yfov"])),
                                      None if aspect is None else float(aspect)))
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        raise FsglError(f"{path}: a camera or node is malformed ({type(exc).__name__}: {exc})") from None
    return cameras


def pick_camera(path: Path, turn: np.ndarray, choice: int | str) -> GltfCamera:
    """The camera ``choice`` of the file: its index among gltf_cameras, or its name."""
    cameras = gltf_cameras(path, turn)
    if not cameras:
        raise FsglError(f"{path}: the file has no perspective camera")
    if isinstance(choice, str) and choice.isdigit():
        choice = int(choice)
    if isinstance(choice, int):
        if not 0 <= choice < len(cameras):
            raise FsglError(f"{path}: no camera {choice}; the file has {len(cameras)} (0 to {len(cameras) - 1})")
        return cameras[choice]
    for camera in cameras:
        if camera.name == choice:
            return camera
    raise FsglError(f"{path}: no camera named {choice!r}; its cameras: {', '.join(c.name for c in cameras)}")


def _vec(value: Any) -> tuple[float, float, float]:
    return tuple(float(v) for v in value)  # type: ignore[return-value]
