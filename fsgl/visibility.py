"""The visibility modes: how the lighting pass answers "is the environment seen from x
in direction w" for each chosen sample (design.md 6). One name each, the same in the
API, the CLI and the GLSL (``VISIBILITY`` define, glsl/visibility/visibility.glsl).

- ``exact``: shadow rays traced through a BVH of the triangles (fsgl/passes/bvh.py).
- ``voxel``: shadow rays marched through a GPU voxelisation of the scene with an
  occupancy mip pyramid for empty-space skipping (fsgl/passes/voxels.py).
- ``cube``: layered distance cube maps rendered from a reference point per object,
  searched along the ray as distance impostors (fsgl/passes/cube.py).
"""

from __future__ import annotations

from fsgl.errors import FsglError

VISIBILITY_MODES: dict[str, int] = {"exact": 0, "voxel": 1, "cube": 2}  # name -> GLSL VISIBILITY
DEFAULT_VISIBILITY = "exact"


def check_visibility(name: str) -> str:
    if name not in VISIBILITY_MODES:
        raise FsglError(f"unknown visibility mode {name!r}; choose one of {', '.join(VISIBILITY_MODES)}")
    return name
