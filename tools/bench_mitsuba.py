"""fsgl's time per sample against Mitsuba 3's, on the same scenes, cores and run.

    python tools/bench_mitsuba.py                       # default and glossy scene, 160x120 and 512x384
    python tools/bench_mitsuba.py --sizes 160x120 --errors   # and the time to equal error per map

Each scene at each size, M = 32 samples per pixel, exact visibility: fsgl's samplers
(--samplers, default fs-product and mis) and Mitsuba 3's `direct` integrator with 16 emitter
and 16 BSDF samples at one pixel sample (--variant, default llvm_ad_rgb: its LLVM JIT on
all cores, Embree-class BVH), the median seconds of --repeats renders after an untimed one
(shader compilation, Mitsuba's JIT), taken round-robin; samples per second = pixels x 32 /
seconds; "x mitsuba" = fsgl's seconds per sample over Mitsuba's (<= 1: as fast).
fsgl's G-buffer cache is off (whole renders are timed), and its renders are --aa 1 by
default: 32 samples in every pixel, as Mitsuba's (whose one pixel sample is jittered over
the pixel); --aa 4, fsgl's default, adds 3 x 32 samples in each edge pixel.

--errors adds, per map of assets/env/ at the first size, each sampler's relative MSE at
M = 32 against its own renderer's reference (fsgl: `reference` at 4096; Mitsuba: 1024 spp)
over --seeds renders, and how many times sooner than Mitsuba fsgl reaches its error
(tools/compare_mitsuba.py --mis, with this variant).

Mitsuba's llvm variants need LLVM 19 (Debian's LLVM 15 crashes them): `apt-get install
libllvm19`; DRJIT_LIBLLVM_PATH is set to it when it is found and not set already.
"""

from __future__ import annotations

import argparse
import glob
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LLVM_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1", "/usr/lib/llvm-19/lib/libLLVM.so.19.1",
                   "/usr/lib/*/libLLVM.so.19*", "/usr/lib/llvm-19/lib/libLLVM.so*")
SPP = 32


def use_variant(variant: str) -> None:
    """Point Dr.Jit at LLVM 19 for an llvm variant (before Mitsuba starts its backend)."""
    if not variant.startswith("llvm") or os.environ.get("DRJIT_LIBLLVM_PATH"):
        return
    found = [path for pattern in LLVM_CANDIDATES for path in sorted(glob.glob(pattern))]
    if not found:
        raise SystemExit("bench_mitsuba: Mitsuba's llvm variants need LLVM 19 (apt-get install libllvm19), "
                         "or set DRJIT_LIBLLVM_PATH; --variant scalar_rgb needs neither")
    os.environ["DRJIT_LIBLLVM_PATH"] = found[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", default="default,glossy", help="names under assets/scenes/, comma-separated")
    parser.add_argument("--sizes", default="160x120,512x384", help="comma-separated WxH")
    parser.add_argument("--samplers", default="fs-product,mis")
    parser.add_argument("--variant", default="llvm_ad_rgb")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--aa", type=int, default=1, help="fsgl's sub-pixel positions in edge pixels")
    parser.add_argument("--errors", action="store_true", help="also the time to equal error, per map")
    parser.add_argument("--seeds", type=int, default=8, help="with --errors: renders averaged per sampler")
    args = parser.parse_args()
    use_variant(args.variant)

    import mitsuba as mi

    from fsgl.export.mitsuba import mitsuba_scene_dict
    from fsgl.renderer import Renderer
    from fsgl.resources import ASSETS_DIR
    from fsgl.scene import load_scene
    sys.path.insert(0, str(ROOT / "tools"))
    from compare_mitsuba import compare_noise, sooner

    mi.set_variant(args.variant)
    samplers = args.samplers.split(",")
    sizes = [tuple(int(v) for v in size.split("x")) for size in args.sizes.split(",")]
    print(f"Mitsuba {mi.__version__} {args.variant}, M = {SPP}, exact visibility, fsgl --aa {args.aa}, "
          f"medians of {args.repeats}")
    print(f"{'scene':<8} {'size':>8} {'renderer':<14} {'ms/render':>10} {'Msamples/s':>11} {'x mitsuba':>10}")
    for name in args.scenes.split(","):
        base = load_scene(ASSETS_DIR / "scenes" / f"{name}.toml")
        for width, height in sizes:
            scene = base.with_overrides(width=width, height=height)
            renderer = Renderer(scene)
            renderer.gbuffer_cache.max_bytes = 0
            mis = mitsuba_scene_dict(scene, 1)
            mis["integrator"] = {"type": "direct", "emitter_samples": SPP // 2, "bsdf_samples": SPP // 2}
            loaded = mi.load_dict(mis)
            renders = {sampler: (lambda seed, s=sampler: renderer.render(s, SPP, seed=seed, aa=args.aa))
                       for sampler in samplers}
            renders["mitsuba"] = lambda seed: mi.render(loaded, seed=seed).numpy()
            seconds: dict[str, list[float]] = {key: [] for key in renders}
            for repeat in range(-1, args.repeats):  # -1: untimed (compilation)
                for key, render in renders.items():
                    start = time.perf_counter()
                    render(repeat + 1)
                    if repeat >= 0:
                        seconds[key].append(time.perf_counter() - start)
            theirs = statistics.median(seconds["mitsuba"])
            for key in renders:
                median = statistics.median(seconds[key])
                print(f"{name:<8} {f'{width}x{height}':>8} {key:<14} {median * 1e3:>10.1f} "
                      f"{width * height * SPP / median / 1e6:>11.2f} {median / theirs:>10.2f}", flush=True)
            renderer.release()
        if args.errors:
            width, height = sizes[0]
            print(f"\n{name} {width}x{height}: relative MSE at M = {SPP} (its ratio to Mitsuba's), seconds per "
                  f"render, and how many times sooner than Mitsuba it reaches that error")
            for env_path in sorted((ASSETS_DIR / "env").glob("*.exr")):
                scene = base.with_overrides(width=width, height=height,
                                            environment=replace(base.environment, path=env_path))
                r = compare_noise(scene, samplers, args.seeds, args.variant)
                mitsuba = r["mitsuba"]
                cells = " ".join(f"{key} {r[key][0]:.2e} ({r[key][0] / mitsuba[0]:.2f}x) {r[key][1]:.2f}s "
                                 f"{sooner(r[key], mitsuba):.2f}x sooner" for key in samplers)
                print(f"  {env_path.stem:<16} {cells}   mitsuba {mitsuba[0]:.2e} {mitsuba[1]:.2f}s", flush=True)


if __name__ == "__main__":
    main()
