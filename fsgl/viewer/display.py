"""Drawing the accumulated images in the window: exposure + sRGB (glsl/viewer/display.frag,
the tonemap of fsgl.image_io.tonemap), one image or two split by a divider."""

from __future__ import annotations

import moderngl
import numpy as np

from fsgl.gl import ShaderLoader

DIVIDER_WIDTH_PX = 2.0


class ImageDisplay:
    def __init__(self, ctx: moderngl.Context, loader: ShaderLoader) -> None:
        self.ctx = ctx
        self.program = loader.program("viewer/fullscreen.vert", "viewer/display.frag")
        self.vao = ctx.vertex_array(self.program, [])
        self.textures: list[moderngl.Texture | None] = [None, None]
        self.program["left_image"].value = 0
        self.program["right_image"].value = 1

    def upload(self, slot: int, image: np.ndarray) -> None:
        """Image ``slot`` (0 left/only, 1 right) from an (H, W, 3) float32 array, row 0 = top."""
        h, w = image.shape[:2]
        texture = self.textures[slot]
        if texture is None or texture.size != (w, h):
            if texture is not None:
                texture.release()
            texture = self.ctx.texture((w, h), 3, dtype="f4")
            texture.filter = (moderngl.NEAREST, moderngl.NEAREST)  # render pixels as they are
            texture.repeat_x = texture.repeat_y = False
            self.textures[slot] = texture
        texture.write(np.ascontiguousarray(image, dtype=np.float32).tobytes())

    def draw(self, viewport: tuple[int, int], exposure: float, split: bool, divider_px: float) -> None:
        left = self.textures[0]
        if left is None:
            return
        right = self.textures[1] if split and self.textures[1] is not None else left
        left.use(0)
        right.use(1)
        self.program["split_view"].value = bool(split)
        self.program["divider_px"].value = float(divider_px)
        self.program["divider_width"].value = DIVIDER_WIDTH_PX
        self.program["exposure_scale"].value = float(2.0 ** exposure)
        self.program["viewport"].value = (float(viewport[0]), float(viewport[1]))
        self.vao.render(moderngl.TRIANGLES, vertices=3)

    def release(self) -> None:
        for texture in self.textures:
            if texture is not None:
                texture.release()
        self.textures = [None, None]
        self.vao.release()  # the program is the context's (fsgl.gl.shaders)
