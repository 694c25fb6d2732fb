"""The cameras of a glTF file, perspective and orthographic, placed in fsgl's world.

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
    """A placed camera of a glTF file: its name (the camera's, else its node's, else
    ``camera<N>``), its view, its aspect ratio (None where a perspective one leaves it out;
    an orthographic one's is xmag / ymag) and its projection: perspective of ``fov_y``
    degrees, or orthographic of ``ortho_height`` = 2·ymag world units."""

    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_y: float
    aspect: float | None
    projection: str = "perspective"
    ortho_height: float = Camera().ortho_height

    def camera(self, width: int | None = None, height: int | None = None) -> Camera:
        """The camera for a ``width`` x ``height`` image: a side left out follows the
        file's aspect ratio (square without one), both left out: DEFAULT_HEIGHT high."""
        aspect = self.aspect or 1.0
        if width is None:
            height = height or DEFAULT_HEIGHT
            width = max(1, round(height * aspect))
        elif height is None:
            height = max(1, round(width / aspect))
        return Camera(self.eye, self.target, self.up, self.fov_y, width, height, self.projection, self.ortho_height)


def gltf_cameras(path: Path, turn: np.ndarray) -> list[GltfCamera]:
    """The file's cameras in the order of its scene's nodes, placed and then turned by the
    3x3 ``turn`` (the model's up rotation); one of another type is left out with a warning.
    A one-line FsglError where its JSON cannot be read or a camera is malformed."""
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
            kind = definition.get("type")
            if kind not in ("perspective", "orthographic"):
                warnings.warn(f"{path}: camera {number} is of type {kind!r}, which glTF 2.0 does not "
                              f"define; it is left out")
                continue
            placed = placing @ world
            eye, forward, image_up = placed[:3, 3], -placed[:3, 2], placed[:3, 1]
            name = str(definition.get("name") or node.get("name") or f"camera{number}")
            view = (_vec(eye), _vec(eye + forward / np.linalg.norm(forward)), _vec(image_up))
            if kind == "orthographic":
                # xmag and ymag are half the view's width and height (glTF 2.0, 3.10.3).
                ortho = definition["orthographic"]
                xmag, ymag = abs(float(ortho["xmag"])), abs(float(ortho["ymag"]))
                if not (xmag > 0.0 and ymag > 0.0):
                    raise ValueError(f"camera {number}: orthographic xmag and ymag must not be 0")
                cameras.append(GltfCamera(name, *view, Camera().fov_y, xmag / ymag, "orthographic", 2.0 * ymag))
                continue
            perspective = definition["perspective"]
            aspect = perspective.get("aspectRatio")
            cameras.append(GltfCamera(name, *view, math.degrees(float(perspective["yfov"])),
                                      None if aspect is None else float(aspect)))
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        raise FsglError(f"{path}: a camera or node is malformed ({type(exc).__name__}: {exc})") from None
    return cameras


def pick_camera(path: Path, turn: np.ndarray, choice: int | str) -> GltfCamera:
    """The camera ``choice`` of the file: its index among gltf_cameras, or its name."""
    cameras = gltf_cameras(path, turn)
    if not cameras:
        raise FsglError(f"{path}: the file has no camera")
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
