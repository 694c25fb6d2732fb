"""Image-sized textures that shaders read with texelFetch, allocated a little larger.

llvmpipe compiles a shader once per *variant*, and a variant's key records, for every
texture the shader reads, whether each of its sides is a power of two. A lighting program
used at 64x48 (one side a power of two), 96x72 (none) and 64x64 (both) was thus compiled
three times, ~1 to 20 s each, and a shader-cache entry of one size was of no use to
another. An image-sized texture is therefore allocated with sides that are never powers of
two (one texel more where they would be); texelFetch reads the image's texels exactly as
before, and the spare row and column are never read. Textures whose size a shader reads
(textureSize: the environment map's) are not padded.
"""

from __future__ import annotations

import moderngl


def never_power_of_two(n: int) -> int:
    """The least m >= n (n >= 1) that is not a power of two: n, or n + 1 (1 -> 3)."""
    while n & (n - 1) == 0:  # 1, 2, 4, 8, ...
        n += 1
    return n


def texel_size(width: int, height: int) -> tuple[int, int]:
    """The allocated size of an image-sized texture of ``width`` x ``height`` texels."""
    return never_power_of_two(width), never_power_of_two(height)


def texel_texture(ctx: moderngl.Context, width: int, height: int, components: int, dtype: str,
                  data: bytes | None = None) -> moderngl.Texture:
    """A texture read with texelFetch: ``data`` (GL row order, ``width`` x ``height``
    texels) at texels (0, 0) .. (width - 1, height - 1) of a ``texel_size`` texture."""
    texture = ctx.texture(texel_size(width, height), components, dtype=dtype)
    if data is not None:
        texture.write(data, viewport=(0, 0, width, height))
    return texture
