"""The edge mask of anti-aliasing, drawn on the GPU from the positions' G-buffers (glsl/edges/edges.frag).

fsgl.edges.edge_mask is its numpy twin and says what makes a pixel an edge; this pass gives
the same mask without reading the G-buffers back: with aa = 4 at 256 x 192 to 256 x 256,
reading the 28 targets back and testing them in numpy took 80-150 ms, the draws take 16-28
ms (docs/guide/benchmarks.md, "Anti-aliasing").
"""

from __future__ import annotations

from typing import Sequence

import moderngl
import numpy as np

from fsgl import edges
from fsgl.gl import ShaderLoader
from fsgl.gl.texel_textures import texel_texture
from fsgl.gl.uniforms import set_uniform
from fsgl.passes.gbuffer import GBuffer

# The thresholds of fsgl.edges, compiled in: the twin and the pass cannot drift apart.
DEFINES = {"EDGE_COS_NORMAL": edges.COS_NORMAL, "EDGE_DEPTH_RATIO": edges.EDGE_DEPTH_RATIO,
           "EDGE_COLOR_CONTRAST": edges.EDGE_COLOR_CONTRAST, "EDGE_COLOR_FLOOR": edges.EDGE_COLOR_FLOOR,
           "EDGE_METALLIC": edges.EDGE_METALLIC, "EDGE_ALPHA_RATIO": edges.EDGE_ALPHA_RATIO,
           "EDGE_GLOSSY_ALPHA": edges.EDGE_GLOSSY_ALPHA, "EDGE_COS_GLOSSY_NORMAL": edges.COS_GLOSSY_NORMAL}


class EdgePass:
    def __init__(self, ctx: moderngl.Context, loader: ShaderLoader) -> None:
        self.ctx = ctx
        self.program = loader.program("lighting/fullscreen.vert", "edges/edges.frag", DEFINES)
        self.vao = ctx.vertex_array(self.program, [])
        # Sample a's targets on units 0-6, b's on 7-13: within the 16 every GL 4.x driver has.
        for k, name in enumerate(edges.EDGE_TARGETS):
            set_uniform(self.program, f"a_{name}", k)
            set_uniform(self.program, f"b_{name}", len(edges.EDGE_TARGETS) + k)

    def mask(self, gbuffers: Sequence[GBuffer], shading: bool = True) -> np.ndarray:
        """(H, W) bool, row 0 at the top: fsgl.edges.edge_mask of the G-buffers at the
        positions (the centre's first), computed here."""
        width, height = gbuffers[0].size
        if len(gbuffers) == 1:
            return np.zeros((height, width), bool)
        target = texel_texture(self.ctx, width, height, 1, "f1")
        framebuffer = self.ctx.framebuffer([target])
        try:
            framebuffer.viewport = (0, 0, width, height)
            framebuffer.use()
            framebuffer.clear(0.0, 0.0, 0.0, 0.0, viewport=(0, 0, width, height))
            self.ctx.enable_only(moderngl.NOTHING)
            set_uniform(self.program, "image_size", (width, height))
            set_uniform(self.program, "shading", shading)
            self._bind(gbuffers[0], 0)
            for k, gbuffer in enumerate(gbuffers[1:]):
                self._bind(gbuffer, len(edges.EDGE_TARGETS))
                set_uniform(self.program, "neighbours", k == 0)
                self.vao.render(moderngl.TRIANGLES, vertices=3)
            data = np.frombuffer(framebuffer.read(viewport=(0, 0, width, height), components=1), np.uint8)
            return data.reshape(height, width)[::-1] > 0
        finally:
            framebuffer.release()
            target.release()

    @staticmethod
    def _bind(gbuffer: GBuffer, first_unit: int) -> None:
        for k, name in enumerate(edges.EDGE_TARGETS):
            gbuffer.textures[name].use(first_unit + k)

    def release(self) -> None:
        self.vao.release()  # the program is the context's (fsgl.gl.shaders)
