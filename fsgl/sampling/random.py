"""Random numbers that numpy and GLSL (glsl/common/random.glsl) produce bit for bit.

Why a hand-rolled generator: the renderer draws its per-pixel random numbers in shaders,
and the numpy reference must reproduce those draws exactly so that a test can compare
the two selections cell by cell. Everything here is uint32 arithmetic that wraps modulo
2^32 (as GLSL ``uint`` does), plus one exact conversion to float32.

- ``pcg_hash``: Jarzynski & Olano 2020, "Hash Functions for GPU Rendering" (PCG-RXS-M-XS
  output permutation applied to one LCG step). One word in, one well-mixed word out.
- ``pcg4d``: the same paper's 4-to-4 hash, used to turn (pixel, seed, stream) into a state.
- a stream: ``state <- state * A + C`` (the PCG LCG), output ``pcg_output(state)``; so the
  first output of a stream seeded with ``s`` is ``pcg_hash(s)``.
- ``rand01``: the top 24 bits of an output times 2^-24, a float in [0, 1) that float32
  represents exactly, so the GPU and numpy see the same value.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fsgl import shared_constants as shared
from fsgl.errors import FsglError
from fsgl.shared_constants import (STREAM_BRDF, STREAM_DITHER, STREAM_ENV, STREAM_FS_MIS_ENV,  # noqa: F401
                                   STREAM_FS_MIS_GRID, STREAM_FS_PRODUCT, STREAM_FS_PRODUCT_LIGHTS, STREAM_MIS_BRDF,
                                   STREAM_MIS_ENV,
                                   STREAM_REFERENCE, STREAM_RESAMPLE, STREAM_SHADOW_RAYS)

U32 = np.uint32
PCG_MULTIPLIER = U32(shared.PCG_MULTIPLIER)
PCG_INCREMENT = U32(shared.PCG_INCREMENT)
_PCG_OUTPUT_MULTIPLIER = U32(shared.PCG_OUTPUT_MULTIPLIER)
_PCG4D_MULTIPLIER = U32(shared.PCG4D_MULTIPLIER)
_PCG4D_INCREMENT = U32(shared.PCG4D_INCREMENT)
_INV_2_24 = np.float32(shared.INV_2_24)  # 2^-24, exact

# The stream numbers for seed_for (one per consumer) live in fsgl/shared_constants.py, which
# GLSL gets them from too; re-exported here for the samplers.


def _u32(x: ArrayLike) -> NDArray[np.uint32]:
    # At least 1-d: numpy warns on overflow of *scalar* integers, not of arrays.
    return np.array(x, dtype=np.uint32, ndmin=1)


def _shaped(x: NDArray, like: ArrayLike) -> NDArray:
    return x.reshape(np.shape(like))


def pcg_output(state: ArrayLike) -> NDArray[np.uint32]:
    """PCG's RXS-M-XS output permutation of a 32-bit state."""
    s = _u32(state)
    word = ((s >> ((s >> U32(28)) + U32(4))) ^ s) * _PCG_OUTPUT_MULTIPLIER
    return _shaped((word >> U32(22)) ^ word, state)


def pcg_hash(v: ArrayLike) -> NDArray[np.uint32]:
    """Jarzynski & Olano's ``pcg`` hash: ``uint pcg_hash(uint v)`` in GLSL."""
    return pcg_output(_u32(v) * PCG_MULTIPLIER + PCG_INCREMENT).reshape(np.shape(v))


def pcg4d(v: ArrayLike) -> NDArray[np.uint32]:
    """Jarzynski & Olano's ``pcg4d``: last axis of length 4 in, 4 hashed words out."""
    a = np.array(v, dtype=np.uint32, ndmin=2)
    if a.shape[-1] != 4:
        raise FsglError(f"pcg4d wants a last axis of length 4, got shape {a.shape}")
    a = a * _PCG4D_MULTIPLIER + _PCG4D_INCREMENT
    x, y, z, w = (a[..., k].copy() for k in range(4))
    for rounds in range(2):
        x += y * w
        y += z * x
        z += x * y
        w += y * z
        if rounds == 0:
            x, y, z, w = (c ^ (c >> U32(16)) for c in (x, y, z, w))
    return np.stack([x, y, z, w], axis=-1).reshape(np.shape(v))


def seed_for(pixel: ArrayLike, seed: ArrayLike, stream: ArrayLike) -> NDArray[np.uint32]:
    """The initial stream state of ``pixel`` (last axis (x, y)) for a frame ``seed``.

    GLSL: ``uint seed_for(uvec2 pixel, uint seed, uint stream)``. Different streams (see
    the ``STREAM_*`` constants) give independent numbers for the same pixel and seed.
    ``seed`` and ``stream`` broadcast against the pixels' leading axes.
    """
    p = np.array(pixel, dtype=np.uint32, ndmin=1)
    if p.shape[-1] != 2:
        raise FsglError(f"pixel wants a last axis of length 2, got shape {p.shape}")
    words = np.empty(p.shape[:-1] + (4,), dtype=np.uint32)
    words[..., :2] = p
    words[..., 2] = np.asarray(seed, dtype=np.uint32)
    words[..., 3] = np.asarray(stream, dtype=np.uint32)
    return pcg4d(words)[..., 0].reshape(np.shape(pixel)[:-1])


def pcg_next(state: ArrayLike) -> tuple[NDArray[np.uint32], NDArray[np.uint32]]:
    """One step of a stream: (output, new state). GLSL: ``uint pcg_next(inout uint state)``."""
    new = _u32(state) * PCG_MULTIPLIER + PCG_INCREMENT
    return pcg_output(new).reshape(np.shape(state)), new.reshape(np.shape(state))


def to_unit_float(word: ArrayLike) -> NDArray[np.float32]:
    """Top 24 bits of ``word`` as a float32 in [0, 1); exact in float32 and in GLSL."""
    return ((_u32(word) >> U32(8)).astype(np.float32) * _INV_2_24).reshape(np.shape(word))


def rand01(state: ArrayLike) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """One uniform float32 in [0, 1) and the advanced state. GLSL: ``float rand01(inout uint)``."""
    word, new = pcg_next(state)
    return to_unit_float(word), new


@lru_cache(maxsize=32)
def _jump_table(count: int) -> tuple[NDArray[np.uint32], NDArray[np.uint32]]:
    """(A_k, C_k) with LCG^k(s) = A_k * s + C_k (mod 2^32), for k = 1..count."""
    a = np.empty(count, dtype=np.uint32)
    c = np.empty(count, dtype=np.uint32)
    ak, ck = 1, 0
    mult, inc = int(PCG_MULTIPLIER), int(PCG_INCREMENT)
    for k in range(count):
        ak, ck = (ak * mult) % 2**32, (ck * mult + inc) % 2**32
        a[k], c[k] = ak, ck
    return a, c


def rand01_many(state: ArrayLike, count: int) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """``count`` successive ``rand01`` draws of each state at once (jump-ahead, no loop).

    Returns (values of shape state.shape + (count,), the states after ``count`` steps).
    """
    s = _u32(state)[..., None]
    if count == 0:
        return np.zeros(np.shape(state) + (0,), np.float32), _u32(state).reshape(np.shape(state))
    a, c = _jump_table(count)
    states = s * a + c
    values = to_unit_float(pcg_output(states))
    return values.reshape(np.shape(state) + (count,)), states[..., -1].reshape(np.shape(state))


def stream_states(rng: ArrayLike, grid_count: int) -> NDArray[np.uint32]:
    """One uint32 stream state per grid, flattened; an FsglError if the counts differ."""
    states = np.asarray(rng, dtype=np.uint32).reshape(-1)
    if states.size != grid_count:
        raise FsglError(f"{states.size} rng states for {grid_count} grids")
    return states
