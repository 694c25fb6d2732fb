"""Time texelFetch from a buffer texture against a 2D texture of 4096 texels a row, in one run.

    python tools/bench_texel_fetch.py
    LP_NUM_THREADS=1 python tools/bench_texel_fetch.py --rounds 512   # steadier numbers

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout.)

Why fsgl's sampling tables and BVH are buffer textures (fsgl/gl/buffer_textures.py): a
compute kernel (tests/glsl/texel_fetch.comp) reads pseudo-random items of one table, the
same items from either layout, FETCHES at a time (independent reads, as a BVH node's two
texels or a table walk's neighbours), in the formats fsgl reads: R32F (the tables) and
RGBA32UI (the BVH's nodes). The table is ``--items`` texels (default 1M: larger than the
L2 cache, as a real map's tables and a big scene's BVH are). Each case prints the median
of ``--repeats`` timed dispatches per layout (taken in turns) and their ratio buffer / 2D (below 1: the
buffer texture is faster). Both layouts must sum to the same values (checked).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fsgl.gl import ShaderLoader, create_headless_context
from fsgl.gl.bindings import BINDING_FREE
from fsgl.gl.buffer_textures import BufferTexture
from fsgl.gl.texel_textures import texel_texture
from kernel_timing import Dispatch, median_dispatch_seconds  # tools/, the script's folder

KERNELS = Path(__file__).resolve().parent.parent / "tests" / "glsl"  # the test and benchmark kernels
ROW = 4096  # texels a row of the 2D layout
FORMATS = {"r32f": (1, np.float32, "f4"), "rgba32ui": (4, np.uint32, "u4")}  # components, numpy, moderngl


def table(fmt: str, items: int, rng: np.random.Generator) -> np.ndarray:
    components, numpy_type, _ = FORMATS[fmt]
    if numpy_type is np.float32:
        return rng.random(items * components, dtype=np.float32)
    return rng.integers(0, 256, items * components, dtype=np.uint32)


def time_case(loader: ShaderLoader, fmt: str, fetches: int, values: np.ndarray, invocations: int,
              rounds: int, repeats: int) -> tuple[float, float]:
    """Median seconds of one dispatch from the buffer texture and from the 2D texture."""
    ctx = loader.ctx
    components, _, dtype = FORMATS[fmt]
    items = values.size // components
    rows = -(-items // ROW)
    padded = np.zeros(rows * ROW * components, values.dtype)
    padded[:values.size] = values
    layouts = {"buffer": BufferTexture(ctx, values, components, "the benchmark table"),
               "2d": texel_texture(ctx, ROW, rows, components, dtype, padded.tobytes())}
    sums = {name: ctx.buffer(reserve=invocations * 16) for name in layouts}  # one each: compared after

    def dispatch(name: str) -> Dispatch:
        kernel = loader.compute(str(KERNELS / "texel_fetch.comp"), defines={
            "BUFFER_TEXTURE": int(name == "buffer"), "UINT4": int(fmt == "rgba32ui"), "FETCHES": fetches})
        kernel["items"] = items
        kernel["rounds"] = rounds
        kernel["table"] = 0

        def bind() -> None:
            layouts[name].use(0)
            sums[name].bind_to_storage_buffer(BINDING_FREE)
        return Dispatch(bind, kernel, invocations // 64)

    medians = median_dispatch_seconds(ctx, {name: dispatch(name) for name in layouts}, repeats)
    same = sums["buffer"].read() == sums["2d"].read()
    for resource in (*layouts.values(), *sums.values()):
        resource.release()
    if not same:
        raise SystemExit(f"{fmt} x {fetches}: the two layouts read different texels")
    return medians["buffer"], medians["2d"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=1 << 20, help="texels of the table (default 1M)")
    parser.add_argument("--invocations", type=int, default=1 << 16, help="kernel invocations (default 64k)")
    parser.add_argument("--rounds", type=int, default=128, help="rounds of FETCHES reads an invocation")
    parser.add_argument("--repeats", type=int, default=9, help="timed dispatches per layout (median)")
    args = parser.parse_args()
    loader = ShaderLoader(create_headless_context())  # the kernel by path, its #includes from glsl/
    rng = np.random.default_rng(1)
    print(f"{args.items} texels, {args.invocations} invocations x {args.rounds} rounds; "
          f"median of {args.repeats} dispatches")
    print(f"{'format':>9} {'fetches':>7} {'buffer ms':>10} {'2D ms':>8} {'buffer/2D':>9} {'ns/fetch (buffer, 2D)':>22}")
    for fmt in FORMATS:
        values = table(fmt, args.items, rng)
        for fetches in (1, 2, 4):
            buffer_s, texture_s = time_case(loader, fmt, fetches, values, args.invocations, args.rounds,
                                            args.repeats)
            reads = args.invocations * args.rounds * fetches
            print(f"{fmt:>9} {fetches:>7} {buffer_s * 1e3:>10.1f} {texture_s * 1e3:>8.1f} "
                  f"{buffer_s / texture_s:>9.2f} {buffer_s / reads * 1e9:>11.2f} {texture_s / reads * 1e9:>9.2f}")


if __name__ == "__main__":
    main()
