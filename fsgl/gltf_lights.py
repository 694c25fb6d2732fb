"""The KHR_lights_punctual lights of a glTF file, placed in fsgl's world (fsgl.lights.Light).

A light sits at its node's origin and shines along the node's -Z (KHR_lights_punctual);
its node's world matrix (fsgl.gltf_nodes) places it, and the model's up turn
(fsgl.model.up_rotation) then turns it as it turns the meshes. The node's scale does not
change the light. Intensities are read as they are (fsgl.lights: 1 cd = 1 unit of intensity).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from fsgl.errors import FsglError
from fsgl.gltf_json import LIGHTS_PUNCTUAL, read_json
from fsgl.gltf_nodes import placed_nodes
from fsgl.lights import DEFAULT_OUTER_CONE_DEG, Light


def gltf_lights(path: Path, turn: np.ndarray) -> tuple[Light, ...]:
    """The file's lights in the order of its scene's nodes, placed and then turned by the
    3x3 ``turn``; () where the file has none or its JSON cannot be read (trimesh has read
    the meshes). A one-line FsglError where a light or its node is malformed."""
    header = read_json(path)
    if header is None:
        return ()
    definitions = header.get("extensions", {}).get(LIGHTS_PUNCTUAL, {}).get("lights", [])
    if not definitions:
        return ()
    lights = []
    try:
        for index, world in placed_nodes(header):
            node = header["nodes"][index]
            extension = node.get("extensions", {}).get(LIGHTS_PUNCTUAL)
            if extension is None:
                continue
            number = int(extension["light"])
            definition = definitions[number]
            placed = turn @ world[:3, :3]
            lights.append(_light(definition, turn @ world[:3, 3], -placed[:, 2],
                                 str(definition.get("name") or node.get("name") or f"light{number}")))
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        raise FsglError(f"{path}: a light or its node is malformed ({type(exc).__name__}: {exc})") from None
    except FsglError as exc:
        raise FsglError(f"{path}: {exc}") from None
    return tuple(lights)


def _light(definition: dict[str, Any], position: np.ndarray, direction: np.ndarray, name: str) -> Light:
    kind = definition["type"]
    spot = definition.get("spot", {}) if kind == "spot" else {}
    range_ = definition.get("range")
    return Light(kind, intensity=float(definition.get("intensity", 1.0)),
                 color=tuple(float(c) for c in definition.get("color", (1.0, 1.0, 1.0))),  # type: ignore[arg-type]
                 position=tuple(float(v) for v in position),  # type: ignore[arg-type]
                 direction=tuple(float(v) for v in direction),  # type: ignore[arg-type]
                 range=None if range_ is None else float(range_),
                 inner_cone_deg=math.degrees(float(spot.get("innerConeAngle", 0.0))),
                 outer_cone_deg=math.degrees(float(spot.get("outerConeAngle", math.radians(DEFAULT_OUTER_CONE_DEG)))),
                 name=name)
