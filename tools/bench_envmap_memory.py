"""Host memory and time of an environment map's sampling tables and upload (EnvironmentTextures),
and of fs-product's tables (ProductTables).

    python tools/bench_envmap_memory.py                 # 16384x8192: 1.5 GiB of radiance
    python tools/bench_envmap_memory.py --height 2048   # 4096x2048, what llvmpipe takes

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout;
PYTHONPATH pointing at an older checkout measures that one.)

The map is synthetic float32 radiance already in memory: a smooth sky with a small sun.
llvmpipe does not take a map of 2 GiB (MapLimits), so the buffer textures are made on a
stand-in context that reports a driver keeping any map whole (MapLimits.of it fits) and
receives their data as a driver does: it reads them where they lie and keeps nothing. What this measures is thus the host side:
building the tables and the arrays the upload passes. Printed: the wall time, the peak of
tracemalloc (numpy's and Python's allocations) and the growth of the resident peak
(VmHWM of /proc/self/status, reset once the map is made; Linux), both beyond the map.
"""

from __future__ import annotations

import argparse
import math
import time
import tracemalloc
from pathlib import Path
from typing import Any, Callable, TypeVar

import numpy as np

from bench_big_mesh import memory_mib

T = TypeVar("T")
BAND_ROWS = 256  # the synthetic map is made in bands of rows: no whole-map temporaries


class StandInBuffer:
    def __init__(self, reserve: int) -> None:
        self.nbytes, self.bytes_written, self.glo = reserve, 0, 0

    def write(self, data: Any, offset: int = 0) -> None:
        self.bytes_written += memoryview(data).nbytes

    def release(self) -> None:
        pass


class StandInGlCalls:
    """fsgl.gl.buffer_textures' GL functions, doing nothing (a texture name of 1)."""

    @staticmethod
    def create(target: int, count: int, name: Any) -> None:
        name._obj.value = 1  # ctypes.byref(c_uint)

    @staticmethod
    def get_integer(what: int, value: Any) -> None:
        value._obj.value = (1 << 31) - 1  # GL_MAX_TEXTURE_BUFFER_SIZE: no limit

    attach = bind_unit = delete = staticmethod(lambda *args: None)


class StandInContext:
    """Where moderngl's context would hand the data to a driver without fsgl's limits."""

    info = {"GL_MAX_TEXTURE_SIZE": 1 << 16, "GL_MAX_SHADER_STORAGE_BLOCK_SIZE": 1 << 34}

    def __init__(self) -> None:
        from fsgl.gl import buffer_textures
        buffer_textures._calls[self] = StandInGlCalls()  # type: ignore[index]

    def buffer(self, reserve: int) -> StandInBuffer:
        return StandInBuffer(reserve)


def sky_with_sun(height: int) -> np.ndarray:
    """(H, 2H, 3) float32: brighter towards the zenith, varying around, and a 1°-wide sun
    of 1e5 at 40° elevation."""
    width = 2 * height
    radiance = np.empty((height, width, 3), np.float32)
    u = ((np.arange(width) + 0.5) / width).astype(np.float32)
    around = 1 + np.float32(0.2) * np.sin(np.float32(2 * math.pi) * u)
    colour = np.array([0.4, 0.6, 1.0], np.float32)
    sun_v, sun_u, sun_radius = 50 / 180, 0.3, 0.5 / 180
    for first in range(0, height, BAND_ROWS):
        v = (np.arange(first, min(height, first + BAND_ROWS)) / (height - 1)).astype(np.float32)
        sky = (np.float32(0.2) + np.maximum(np.cos(np.float32(math.pi) * v), 0))[:, None] * around
        radiance[first:first + len(v)] = sky[..., None] * colour
        near = np.abs(v - sun_v) < sun_radius
        if near.any():
            rows = first + np.flatnonzero(near)
            cols = np.flatnonzero(np.abs(u - sun_u) < sun_radius / 2)  # u spans 360°, v 180°
            radiance[rows[:, None], cols[None, :]] = 1e5
    return radiance


def reset_peak_memory() -> bool:
    """VmHWM back to the current resident size (Linux >= 4.0)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--height", type=int, default=8192, help="map height; the width is twice that")
    args = parser.parse_args()

    from fsgl.envmap import EnvironmentMap, MapLimits
    from fsgl.passes.lighting import EnvironmentTextures
    from fsgl.product_tables import ProductTables

    ctx = StandInContext()
    assert MapLimits.of(ctx).fits(args.height)
    envmap = EnvironmentMap(sky_with_sun(args.height))
    gib = envmap.radiance.nbytes / 2**30
    print(f"map {envmap.width}x{envmap.height}: {gib:.2f} GiB of radiance", flush=True)
    exact_peak = reset_peak_memory()
    textures, seconds, traced_peak, rss_growth = measured(lambda: EnvironmentTextures(ctx, envmap))  # type: ignore[arg-type]
    assert textures.texture.buffer.bytes_written == envmap.width * envmap.height * 16, "the map was not written whole"
    buffers = sum(table.buffer.nbytes for table in textures.tables.values()) / 2**20
    note = "" if exact_peak else " (VmHWM not reset: includes making the map)"
    print(f"EnvironmentTextures {seconds:6.2f} s   tracemalloc peak {traced_peak / 2**20:7.0f} MiB "
          f"({traced_peak / envmap.radiance.nbytes:.2f}x the map)   resident peak +{rss_growth:.0f} MiB{note}"
          f"   buffers {buffers:.0f} MiB")
    # fs-product's tables, built when a program first reads them (EnvironmentTextures.bind).
    reset_peak_memory()
    product, seconds, traced_peak, rss_growth = measured(
        lambda: ProductTables.from_summary(textures.block_summary, envmap.radiance))
    print(f"ProductTables       {seconds:6.2f} s   tracemalloc peak {traced_peak / 2**20:7.0f} MiB "
          f"({traced_peak / envmap.radiance.nbytes:.2f}x the map)   resident peak +{rss_growth:.0f} MiB{note}"
          f"   buffer {product.packed().nbytes / 2**20:.0f} MiB")


def measured(build: Callable[[], T]) -> tuple[T, float, int, float]:
    """What ``build`` returns, its seconds, its tracemalloc peak (bytes) and the growth of
    the resident peak (MiB) while it ran."""
    rss_before, _ = memory_mib()
    tracemalloc.start()
    start = time.perf_counter()
    result = build()
    seconds = time.perf_counter() - start
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    _, rss_peak = memory_mib()
    return result, seconds, traced_peak, rss_peak - rss_before

if __name__ == "__main__":
    main()
