"""fsgl against Mitsuba 3 (scalar_rgb, `direct`) on interior pixels, two ways.

    python tools/compare_mitsuba.py [--width 128 --height 96 --spp 1024] [--env a.exr ...]
    python tools/compare_mitsuba.py --mis [--samplers mis,env] [--seeds 12] [--env a.exr ...]

The first prints relative MSE and the mean ratio of fsgl's `reference` against Mitsuba's
render per environment map, the render times, and writes side-by-side PNGs under --out
(default out/mitsuba/). With --mis it compares noise instead: each fsgl sampler at M = 32
against fsgl's `reference` (M = 4096, pixel centres), and Mitsuba's MIS with 16 emitter and
16 BSDF samples (one pixel sample, box filter) against Mitsuba at 1024 spp; the relative
MSE of each, averaged over --seeds renders, their ratio fsgl / Mitsuba, the median time
of a render, and how many times sooner fsgl reaches its error than Mitsuba would (whose
error falls as 1/samples, so that it needs t_m·e_m/e_f for error e_f); same cores.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from fsgl.image_io import write_image  # noqa: E402
from fsgl.metrics import interior_mask, mean_ratio, relative_mse  # noqa: E402
from fsgl.renderer import Renderer  # noqa: E402
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE  # noqa: E402
from fsgl.scene import Scene, load_scene  # noqa: E402
from mitsuba_reference import VARIANT, render_loaded, render_mitsuba  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_errors import timed_errors  # noqa: E402


def compare(scene: Scene, spp: int, mitsuba_spp: int) -> dict[str, float | np.ndarray]:
    start = time.perf_counter()
    renderer = Renderer(scene)
    renderer.gbuffer_cache.max_bytes = 0  # time whole renders, G-buffers included (fsgl.gbuffer_cache)
    gbuffer = renderer.gbuffer()
    normal = gbuffer.read("normal")
    mask = interior_mask(gbuffer.read("position")[..., 3] > 0, normal[..., 3], normal[..., :3])
    ours = renderer.render("reference", spp=spp, pixel_filter="box")
    fsgl_seconds = time.perf_counter() - start
    renderer.release()
    start = time.perf_counter()
    theirs = render_mitsuba(scene, mitsuba_spp)
    mitsuba_seconds = time.perf_counter() - start
    return {"relmse": relative_mse(ours, theirs, mask), "ratio": mean_ratio(ours, theirs, mask),
            "pixels": int(mask.sum()), "fsgl_s": fsgl_seconds, "mitsuba_s": mitsuba_seconds,
            "ours": ours, "theirs": theirs}


def compare_noise(scene: Scene, samplers: list[str], seeds: int,
                  variant: str = VARIANT) -> dict[str, tuple[float, float]]:
    """(mean relative MSE, median seconds) over ``seeds`` renders at M = 32: each fsgl
    sampler and Mitsuba's MIS ("mitsuba", rendered with ``variant``; an llvm variant needs
    DRJIT_LIBLLVM_PATH, tools/bench_mitsuba.py)."""
    import mitsuba as mi

    from fsgl.export.mitsuba import mitsuba_scene_dict

    renderer = Renderer(scene)
    renderer.gbuffer_cache.max_bytes = 0  # time whole renders, G-buffers included (fsgl.gbuffer_cache)
    gbuffer = renderer.gbuffer()
    normal = gbuffer.read("normal")
    mask = interior_mask(gbuffer.read("position")[..., 3] > 0, normal[..., 3], normal[..., :3])
    reference = renderer.render("reference", spp=4096, pixel_filter="center")
    results = {name: timed_errors(lambda seed, name=name: renderer.render(name, 32, seed=seed), seeds, reference, mask)
               for name in samplers}
    renderer.release()
    mi.set_variant(variant)
    theirs_reference = render_loaded(mi.load_dict(mitsuba_scene_dict(scene, 1024)), seed=10_000)
    mis = mitsuba_scene_dict(scene, 1)
    mis["integrator"] = {"type": "direct", "emitter_samples": 16, "bsdf_samples": 16}
    loaded = mi.load_dict(mis)
    results["mitsuba"] = timed_errors(lambda seed: render_loaded(loaded, seed=seed), seeds, theirs_reference, mask)
    return results


def sooner(fsgl: tuple[float, float], mitsuba: tuple[float, float]) -> float:
    """How many times sooner fsgl reaches its own error than Mitsuba would: Mitsuba's error
    falls as 1/samples, so it needs t_m·e_m/e_f seconds for error e_f."""
    (error, seconds), (mitsuba_error, mitsuba_seconds) = fsgl, mitsuba
    return mitsuba_seconds * mitsuba_error / error / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--env", type=Path, nargs="*",
                        default=sorted((ASSETS_DIR / "env").glob("*.exr")), help="maps (default: every map in assets/env/)")
    parser.add_argument("--width", type=int, default=128)
    parser.add_argument("--height", type=int, default=96)
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument("--mitsuba-spp", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("out/mitsuba"))
    parser.add_argument("--mis", action="store_true", help="compare the noise at M = 32 with Mitsuba's 16+16 MIS")
    parser.add_argument("--samplers", default="mis", help="with --mis: fsgl samplers, comma-separated")
    parser.add_argument("--seeds", type=int, default=12, help="with --mis: renders averaged per sampler")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    base = load_scene(args.scene)
    if args.mis:
        samplers = args.samplers.split(",")
        print("per sampler: relative MSE (its ratio to Mitsuba's) seconds per render, and how many "
              "times sooner it reaches that error than Mitsuba's 16+16 MIS would")
        print(f"{'map':<16} " + " ".join(f"{name:>34}" for name in samplers) + f" {'mitsuba 16+16':>20}")
        for env_path in args.env:
            scene = base.with_overrides(width=args.width, height=args.height,
                                        environment=replace(base.environment, path=env_path))
            r = compare_noise(scene, samplers, args.seeds)
            theirs = r["mitsuba"]
            cells = " ".join(f"{r[n][0]:>9.2e} ({r[n][0] / theirs[0]:5.2f}x) {r[n][1]:5.2f}s "
                             f"{sooner(r[n], theirs):5.2f}x" for n in samplers)
            print(f"{env_path.stem:<16} {cells} {theirs[0]:>9.2e} {theirs[1]:>8.2f}s", flush=True)
        return
    print(f"{'map':<16} {'relMSE':>10} {'mean ratio':>11} {'pixels':>7} {'fsgl s':>7} {'mitsuba s':>9}")
    for env_path in args.env:
        scene = base.with_overrides(width=args.width, height=args.height,
                                    environment=replace(base.environment, path=env_path))
        r = compare(scene, args.spp, args.mitsuba_spp or args.spp)
        print(f"{env_path.stem:<16} {r['relmse']:>10.2e} {r['ratio']:>11.4f} {r['pixels']:>7} "
              f"{r['fsgl_s']:>7.1f} {r['mitsuba_s']:>9.1f}")
        write_image(args.out / f"{env_path.stem}.png", np.concatenate([r["ours"], r["theirs"]], axis=1), -1.0)


if __name__ == "__main__":
    main()
