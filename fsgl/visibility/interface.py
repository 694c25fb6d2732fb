"""The one build interface of the visibility modes (fsgl.visibility): what every mode
module's ``build(ctx, loader, geometry, options)`` takes, and the structure it returns.

Apart from the registry, so that the mode modules can name these without importing it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import moderngl

# `voxel`: voxels along the scene's longest side (fewer where voxel.MAX_VOXELS says so).
# See tools/bench_visibility.py for the measured trade-off; the default scene's 48-unit
# ground makes a voxel 48/DEFAULT_VOXEL_RESOLUTION wide.
DEFAULT_VOXEL_RESOLUTION = 2048
# `cube`: texels along a face of an object's distance cube. Chosen by measurement on the
# default scene with cube.MARCH_STEPS (fsgl/visibility/cube.py): larger faces help less.
DEFAULT_CUBE_FACE_SIZE = 256


class VisibilityStructure(Protocol):
    """What a visibility mode uploads: bound before each lighting pass."""

    # Whether the mode's query reads the `shadow_offset` uniform (the cube mode's; the lighting
    # pass sets it from the geometry where it does).
    uses_shadow_offset: bool

    @property
    def defines(self) -> dict[str, int]:
        """#defines the mode's GLSL needs to read this structure (the lighting pass
        compiles with them after the mode's own; part of its program cache key)."""
        ...

    def bind(self, program: moderngl.Program) -> None:
        """Bind what the query reads: buffers, textures, the layout's uniforms."""
        ...

    def release(self) -> None: ...


@dataclass(frozen=True)
class VisibilityOptions:
    """The modes' settings (Renderer's keyword arguments of the same names); each
    mode's build reads its own and checks it."""

    voxel_resolution: int = DEFAULT_VOXEL_RESOLUTION
    cube_face_size: int = DEFAULT_CUBE_FACE_SIZE
