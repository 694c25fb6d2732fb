"""The visibility modes: how the lighting pass answers "is the environment seen from x
in direction w" for each chosen sample (docs/conventions.md 6). One name each, the same in
the API, the CLI, the viewer and the GLSL (``VISIBILITY`` define, glsl/visibility/visibility.glsl).

One module per mode, named as its GLSL file in glsl/visibility/, each with the same
``build(ctx, loader, geometry, options) -> VisibilityStructure`` (interface.py):

- ``exact`` (bvh.py, bvh.glsl): shadow rays traced through a BVH of the triangles.
- ``voxel`` (voxel.py, voxel.glsl; built by glsl/visibility/voxel/): shadow rays marched
  through a GPU voxelisation of the scene with an occupancy mip pyramid for empty-space
  skipping.
- ``cube`` (cube.py, cube.glsl; built by glsl/visibility/cube/): layered distance cube
  maps rendered from a reference point per object, searched along the ray as distance
  impostors.

A new mode is a module with ``build``, a GLSL file with its query, a record in ``MODES``
and a branch in visibility.glsl.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import moderngl

from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader
from fsgl.visibility import bvh, cube, voxel
from fsgl.visibility.none import NO_VISIBILITY, VISIBILITY_NONE
from fsgl.visibility.interface import (DEFAULT_CUBE_FACE_SIZE, DEFAULT_VOXEL_RESOLUTION, VisibilityOptions,
                                       VisibilityStructure)

__all__ = ["DEFAULT_CUBE_FACE_SIZE", "DEFAULT_VOXEL_RESOLUTION", "MODES", "NO_VISIBILITY", "VISIBILITY_NONE",
           "VisibilityMode",
           "VisibilityOptions", "VisibilityStructure", "check_visibility", "visibility_defines"]

Build = Callable[[moderngl.Context, ShaderLoader, SceneGeometry, VisibilityOptions], VisibilityStructure]


@dataclass(frozen=True)
class VisibilityMode:
    name: str      # the API's, the CLI's and the viewer's
    glsl_id: int   # the value of the VISIBILITY define that selects it in visibility.glsl
    summary: str
    build: Build


MODES: dict[str, VisibilityMode] = {mode.name: mode for mode in (
    VisibilityMode("exact", 0, "shadow rays traced through a BVH of the triangles", bvh.build),
    VisibilityMode("voxel", 1, "shadow rays marched through a voxelisation of the scene", voxel.build),
    VisibilityMode("cube", 2, "shadow rays searched in per-object distance cube maps", cube.build),
)}
_MODE_DEFINES = {**{f"VISIBILITY_{mode.name.upper()}": mode.glsl_id for mode in MODES.values()},
                 "VISIBILITY_NONE": VISIBILITY_NONE}


def check_visibility(name: str) -> str:
    if name not in MODES:
        raise FsglError(f"unknown visibility mode {name!r}; choose one of {', '.join(MODES)}")
    return name


def visibility_defines(name: str) -> dict[str, int]:
    """The #defines of glsl/visibility/visibility.glsl for mode ``name``: VISIBILITY, and
    one VISIBILITY_<MODE> per mode to compare it with."""
    return {"VISIBILITY": MODES[check_visibility(name)].glsl_id, **_MODE_DEFINES}
