"""On-screen text: rows of text drawn with Pillow's built-in font (the default font,
FreeType Aileron where Pillow has FreeType, else its bitmap font) into an RGBA image on a
translucent box, uploaded as a texture and blended over the image
(glsl/viewer/overlay.*). A block is re-rasterised only when its text changes."""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from fsgl.gl import ShaderLoader

Rows = tuple[tuple[str, ...], ...]   # rows of cells; cells of a column are left-aligned
Colour = tuple[int, int, int, int]

WHITE: Colour = (255, 255, 255, 255)
RED: Colour = (255, 110, 90, 255)
BOX: Colour = (0, 0, 0, 160)
OPAQUE_BOX: Colour = (0, 0, 0, 225)
PADDING = 5
COLUMN_GAP = 12


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, ValueError, OSError):  # Pillow without FreeType: the bitmap font
        return ImageFont.load_default()


def rasterize(rows: Rows, size: int = 13, colour: Colour = WHITE, box: Colour = BOX) -> np.ndarray:
    """(H, W, 4) uint8: the rows on a translucent box, row 0 = top."""
    font = _font(size)
    line_height = int(round(size * 1.35))
    columns = max((len(r) for r in rows), default=0)
    widths = [0] * columns
    for row in rows:
        for i, cell in enumerate(row):
            widths[i] = max(widths[i], int(np.ceil(font.getlength(cell))))
    width = sum(widths) + COLUMN_GAP * max(0, columns - 1) + 2 * PADDING
    height = line_height * len(rows) + 2 * PADDING
    image = Image.new("RGBA", (max(1, width), max(1, height)), box)
    draw = ImageDraw.Draw(image)
    for j, row in enumerate(rows):
        x = PADDING
        for i, cell in enumerate(row):
            draw.text((x, PADDING + j * line_height), cell, font=font, fill=colour)
            x += widths[i] + COLUMN_GAP
    return np.asarray(image, dtype=np.uint8)


@dataclass
class _Block:
    rows: Rows
    colour: Colour
    size: int
    box: Colour
    texture: moderngl.Texture


class TextOverlay:
    def __init__(self, ctx: moderngl.Context, loader: ShaderLoader) -> None:
        self.ctx = ctx
        self.program = loader.program("viewer/overlay.vert", "viewer/overlay.frag")
        self.program["text_image"].value = 0
        self.vao = ctx.vertex_array(self.program, [])
        self._blocks: dict[str, _Block] = {}

    def block_size(self, name: str, rows: Rows, colour: Colour = WHITE, size: int = 13,
                   box: Colour = BOX) -> tuple[int, int]:
        texture = self._texture(name, rows, colour, size, box)
        return texture.size

    def draw(self, name: str, rows: Rows, x: float, y: float, viewport: tuple[int, int],
             colour: Colour = WHITE, size: int = 13, box: Colour = BOX) -> None:
        """Block ``name`` with its top-left corner at (x, y) framebuffer pixels from the top-left."""
        if not rows:
            return
        texture = self._texture(name, rows, colour, size, box)
        texture.use(0)
        self.program["rect"].value = (float(round(x)), float(round(y)), *map(float, texture.size))
        self.program["viewport"].value = tuple(map(float, viewport))
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self.vao.render(moderngl.TRIANGLE_STRIP, vertices=4)
        self.ctx.disable(moderngl.BLEND)

    def _texture(self, name: str, rows: Rows, colour: Colour, size: int, box: Colour) -> moderngl.Texture:
        block = self._blocks.get(name)
        if block is not None and (block.rows, block.colour, block.size, block.box) == (rows, colour, size, box):
            return block.texture
        pixels = rasterize(rows, size, colour, box)
        h, w = pixels.shape[:2]
        if block is not None and block.texture.size == (w, h):
            texture = block.texture
        else:
            if block is not None:
                block.texture.release()
            texture = self.ctx.texture((w, h), 4, dtype="f1")
            texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        texture.write(pixels.tobytes())
        self._blocks[name] = _Block(rows, colour, size, box, texture)
        return texture

    def release(self) -> None:
        for block in self._blocks.values():
            block.texture.release()
        self._blocks.clear()
        self.vao.release()  # the program is the context's (fsgl.gl.shaders)
