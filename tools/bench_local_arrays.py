"""Time a local GLSL array indexed by a loop counter against the same work without it, in one run.

    python tools/bench_local_arrays.py
    LP_NUM_THREADS=1 python tools/bench_local_arrays.py --rounds 16   # steadier numbers

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout.)

A lead for the samplers that keep per-cell arrays (glsl/sampling/fs_mis_estimator.glsl's 64
cells, grid.glsl's 1024): llvmpipe stores to and loads from a local array lane by lane
even where every lane's index is the same loop counter, as it does the BVH stack's
(docs/guide/benchmarks.md, "Buffer textures and the stack in registers"). The kernel
(tests/glsl/local_array.comp) runs 64 steps a round of: one sin (no array), two sins (no
array), or one sin stored in float a[64] and read back twice. Printed: the median of
``--repeats`` dispatches of each, taken in turn, and what one store and two loads cost
in sins: (array - one sin) / (two sins - one sin).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fsgl.gl import ShaderLoader, create_headless_context
from fsgl.gl.bindings import BINDING_FREE
from kernel_timing import Dispatch, median_dispatch_seconds  # tools/, the script's folder

KERNEL = Path(__file__).resolve().parent.parent / "tests" / "glsl" / "local_array.comp"
VARIANTS = {"one sin": 0, "two sins": 1, "one sin + array": 2}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--invocations", type=int, default=1 << 16)
    parser.add_argument("--rounds", type=int, default=8, help="rounds of 64 steps an invocation")
    parser.add_argument("--repeats", type=int, default=7, help="timed dispatches per variant (median)")
    args = parser.parse_args()
    loader = ShaderLoader(create_headless_context())
    ctx = loader.ctx
    sums = ctx.buffer(reserve=args.invocations * 4)
    sums.bind_to_storage_buffer(BINDING_FREE)
    kernels = {name: loader.compute(str(KERNEL), defines={"VARIANT": variant}) for name, variant in VARIANTS.items()}
    for kernel in kernels.values():
        kernel["rounds"] = args.rounds
    medians = median_dispatch_seconds(
        ctx, {name: Dispatch(lambda: None, kernel, args.invocations // 64) for name, kernel in kernels.items()},
        args.repeats)
    print(f"{ctx.info['GL_RENDERER']}: {args.invocations} invocations x {args.rounds} x 64 steps, "
          f"median of {args.repeats}")
    for name, seconds in medians.items():
        print(f"  {name:<16} {seconds * 1e3:8.1f} ms")
    sin = medians["two sins"] - medians["one sin"]
    print(f"one store and two loads of a[64] cost {(medians['one sin + array'] - medians['one sin']) / sin:.2f} sins")


if __name__ == "__main__":
    main()
