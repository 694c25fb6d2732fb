"""Image-sized textures read with texelFetch are allocated with sides that are never powers
of two (fsgl/gl/texel_textures.py: llvmpipe compiles a shader variant per power-of-two
pattern of its textures), and what is read back is the image alone."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from fsgl.gl.texel_textures import never_power_of_two, texel_size, texel_texture
from fsgl.renderer import Renderer
from test_gl_render import furnace_scene
from conftest import flat_shaded


def is_power_of_two(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0


def test_never_power_of_two() -> None:
    assert [never_power_of_two(n) for n in range(1, 10)] == [3, 3, 3, 5, 5, 6, 7, 9, 9]
    for n in range(1, 5000):
        m = never_power_of_two(n)
        assert not is_power_of_two(m) and m - n <= (2 if n == 1 else 1)


@pytest.mark.parametrize("size", [(1, 1), (2, 3), (64, 48), (64, 64), (37, 29)])
def test_gbuffer_and_mask_textures_are_padded_and_read_back_unpadded(gl_ctx, size) -> None:
    width, height = size
    renderer = Renderer(furnace_scene(flat_shaded(trimesh.creation.icosphere(subdivisions=1)))
                        .with_overrides(width=width, height=height), gl_ctx)
    try:
        gbuffer = renderer.gbuffer()
        assert gbuffer.size == size
        for texture in (*gbuffer.textures.values(), gbuffer.depth):
            assert texture.size == texel_size(width, height)
            assert not any(is_power_of_two(side) for side in texture.size)
        position = gbuffer.read("position")
        assert position.shape == (height, width, 4)
        # The same pixels as an unpadded render: the image's centre is the sphere, its
        # corners the sky.
        assert position[height // 2, width // 2, 3] == 1.0
        if min(size) > 8:
            assert position[0, 0, 3] == position[-1, -1, 3] == 0.0
    finally:
        renderer.release()


def test_texel_texture_places_the_data_at_the_origin(gl_ctx) -> None:
    data = np.arange(4 * 2, dtype=np.uint8).reshape(2, 4)  # GL rows
    texture = texel_texture(gl_ctx, 4, 2, 1, "f1", data.tobytes())
    try:
        assert texture.size == (5, 3)
        stored = np.frombuffer(texture.read(alignment=1), np.uint8).reshape(3, 5)
        np.testing.assert_array_equal(stored[:2, :4], data)
    finally:
        texture.release()
