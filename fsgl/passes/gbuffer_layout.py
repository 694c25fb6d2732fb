"""The G-buffer's layout, in one table: each target's name, colour attachment, texture unit
and what its channels hold.

Python reads it (fsgl/passes/gbuffer.py allocates ``TARGETS`` in order, fsgl/passes/lighting.py
binds each to its unit, fsgl/aovs.py and fsgl/edges.py read the ``.w`` channels by the
``coverage``, ``view_depth`` and ``object_index`` below, fsgl/renderer.py sizes a G-buffer from ``BYTES_PER_PIXEL``), and
ShaderLoader (fsgl/gl/shaders.py) hands every program its locations as #defines
(``GLSL_DEFINES``): ``layout(location = GBUFFER_LOCATION_NORMAL) out vec4 out_normal;`` in
glsl/gbuffer/gbuffer.frag. The texture units stay in fsgl/gl/bindings.py (``UNIT_GBUFFER_<NAME>``,
tests/test_bindings.py checks that every target has one), read in glsl/lighting/surface.glsl
as ``sampler2D gbuffer_<name>``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np


@dataclass(frozen=True)
class Target:
    name: str       # the GBuffer.textures key; gbuffer_<name> in GLSL, out_<name> in gbuffer.frag
    location: int   # its colour attachment, GBUFFER_LOCATION_<NAME> in GLSL
    xyz: str        # what its first three channels hold
    w: str          # what its fourth holds

    @property
    def unit_name(self) -> str:
        """Its texture unit's name in fsgl/gl/bindings.py."""
        return f"UNIT_GBUFFER_{self.name.upper()}"


LAYOUT: tuple[Target, ...] = (
    Target("position", 0, "world position", "coverage: 1 where a triangle was rasterised, 0 cleared"),
    Target("normal", 1, "shading normal, in the geometric normal's hemisphere",
           "view depth: distance along the camera's view axis"),
    Target("albedo", 2, "the material's colour: albedo, conductor specular, pbr base colour or "
           "specular-glossiness c_diff (rgb)",
           "1 where covered"),
    Target("geometric", 3, "geometric normal, toward the viewer",
           "object index: the [[object]] index (exact in float32 below 2^24 objects)"),
    Target("material", 4, "metallic, GGX alpha, the kind's code (MATERIAL_<KIND>)",
           "shadow offset: how far an exact shadow ray starts off the triangle (fsgl.geometry)"),
    Target("emission", 5, "emitted radiance (rgb)", "unused"),
    Target("specular", 6, "specular-glossiness: the specular colour F0 (rgb); 0 for other kinds", "unused"),
)
TARGETS: tuple[str, ...] = tuple(target.name for target in LAYOUT)  # in location order
BY_NAME: dict[str, Target] = {target.name: target for target in LAYOUT}

CHANNELS = 4                # RGBA
BYTES_PER_CHANNEL = 4       # float32 (dtype "f4")
BYTES_PER_TARGET = CHANNELS * BYTES_PER_CHANNEL
DEPTH_BYTES = 4             # the 24-bit depth buffer (+ 8 unused)
BYTES_PER_PIXEL = len(LAYOUT) * BYTES_PER_TARGET + DEPTH_BYTES

W = 3                       # the fourth channel of a (H, W, 4) read-back (GBuffer.read)


# The .w channels by meaning, from G-buffer reads (target -> (H, W, 4) float32).
def coverage(reads: Mapping[str, np.ndarray]) -> np.ndarray:
    """position.w: 1 where a triangle was rasterised, 0 cleared."""
    return reads["position"][..., W]


def view_depth(reads: Mapping[str, np.ndarray]) -> np.ndarray:
    """normal.w: the distance along the camera's view axis; 0 on the background."""
    return reads["normal"][..., W]


def object_index(reads: Mapping[str, np.ndarray]) -> np.ndarray:
    """geometric.w: the object's index, as a float32."""
    return reads["geometric"][..., W]


# What ShaderLoader defines in every program.
GLSL_DEFINES: dict[str, int] = {f"GBUFFER_LOCATION_{target.name.upper()}": target.location for target in LAYOUT}
