"""Per-pass time of every sampler at M = 32, from GL timer queries, as ratios measured in one run.

    python tools/bench_speed.py [--sizes 512x384,1920x1080] [--samplers brdf,...,fs-mis]
                                [--visibility exact,voxel,cube] [--spp 32] [--repeats 3]

For each image size, visibility mode and sampler, after an untimed render that compiles
its shader, the medians over --repeats renders of (fsgl.pass_timer), the repeats taken
round-robin over the samplers so that a passing load on a shared machine weighs on all:

- gbuffer, lighting: GPU time of the G-buffer and lighting passes (GL_TIME_ELAPSED);
- rays: the lighting pass minus the same pass compiled without any shadow test
  (VISIBILITY_NONE): the visibility work, i.e. the M rays alone;
- sampling: the lighting pass without shadow tests: the importance grid, the choice of
  directions, the environment lookups and the estimate;
- readback: the image copied to the host and accumulated (wall clock);
- x mis: the whole render over `mis`'s; x rays: the lighting pass over its rays alone.
--budget-ms B adds a line: does the default sampler with exact visibility render a frame
within B milliseconds (tools/bench_gpu.sh: 16 ms at 1920x1080)?

The default scene (assets/scenes/default.toml). The equal-time table (the error each
sampler reaches in a fixed time) is tools/sampler_table.py's "equal time" column. The
machine may be shared: compare the ratios of one run, not seconds across runs.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from fsgl.defaults import DEFAULT_SAMPLER, DEFAULT_VISIBILITY
from fsgl.pass_timer import PassTimer
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.sampling import SAMPLERS
from fsgl.scene import load_scene
from fsgl.render_hooks import RenderHooks

PASSES = ("gbuffer", "lighting", "readback")


def interleaved_passes(renderer: Renderer, samplers: list[str], spp: int, visibility: str,
                       repeats: int) -> dict[tuple[str, bool], dict[str, float]]:
    """Median seconds of each pass over ``repeats`` renders of each sampler, with rays
    (key (sampler, True)) and without (Renderer.shadow_test off, key (sampler, False)), after an
    untimed render of each. The repeats go round-robin over all of them, so that a load
    that comes and goes on a shared machine weighs on every sampler alike."""
    variants = [(sampler, rays) for sampler in samplers for rays in (True, False)]
    runs: dict[tuple[str, bool], list[dict[str, float]]] = {variant: [] for variant in variants}
    for repeat in range(-1, repeats):  # -1: the untimed render that compiles the shader
        for sampler, rays in variants:
            renderer.shadow_test = rays
            timer = PassTimer(renderer.ctx)
            renderer.render(sampler, spp=spp, seed=max(repeat, 0), visibility=visibility,
                            hooks=RenderHooks(pass_timer=timer))
            if repeat >= 0:
                runs[sampler, rays].append(timer.seconds)
    renderer.shadow_test = True
    return {variant: {name: statistics.median(run[name] for run in variant_runs) for name in PASSES}
            for variant, variant_runs in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--sizes", default="512x384,1920x1080", help="comma-separated WxH")
    parser.add_argument("--samplers", default=",".join(s for s in SAMPLERS if s != "reference"))
    parser.add_argument("--visibility", default="exact,voxel,cube", help="comma-separated modes")
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--budget-ms", type=float, default=None,
                        help="also say whether the default sampler with exact visibility renders within this")
    args = parser.parse_args()
    samplers = args.samplers.split(",")
    if "mis" not in samplers:
        samplers.insert(0, "mis")  # the ratios' denominator
    scene = load_scene(args.scene)
    for size in args.sizes.split(","):
        width, height = (int(v) for v in size.split("x"))
        renderer = Renderer(scene.with_overrides(width=width, height=height))
        renderer.gbuffer_cache.max_bytes = 0  # time whole renders, G-buffers included (fsgl.gbuffer_cache)
        print(f"\n{args.scene.name} {width}x{height}, M = {args.spp}, medians of {args.repeats}; "
              f"{renderer.ctx.info['GL_RENDERER']}")
        print(f"{'visibility':<10} {'sampler':<14} {'gbuffer ms':>10} {'lighting ms':>11} {'rays ms':>8} "
              f"{'sampling ms':>11} {'readback ms':>11} {'total ms':>9} {'x mis':>6} {'x rays':>6}")
        for mode in args.visibility.split(","):
            medians = interleaved_passes(renderer, samplers, args.spp, mode, args.repeats)
            rows = {sampler: (medians[sampler, True], medians[sampler, False]["lighting"]) for sampler in samplers}
            mis_total = sum(rows["mis"][0].values())
            for sampler, (passes, no_rays) in rows.items():
                total = sum(passes.values())
                rays = max(passes["lighting"] - no_rays, 1e-9)
                print(f"{mode:<10} {sampler:<14} {passes['gbuffer'] * 1e3:>10.1f} {passes['lighting'] * 1e3:>11.1f} "
                      f"{rays * 1e3:>8.1f} {no_rays * 1e3:>11.1f} {passes['readback'] * 1e3:>11.1f} "
                      f"{total * 1e3:>9.1f} {total / mis_total:>6.2f} {passes['lighting'] / rays:>6.2f}", flush=True)
            if args.budget_ms is not None and mode == DEFAULT_VISIBILITY and DEFAULT_SAMPLER in rows:
                frame_ms = sum(rows[DEFAULT_SAMPLER][0].values()) * 1e3
                verdict = "within" if frame_ms <= args.budget_ms else "OVER"
                print(f"{DEFAULT_SAMPLER} M = {args.spp}, {mode}, {width}x{height}: {frame_ms:.1f} ms a frame, "
                      f"{verdict} the {args.budget_ms:g} ms budget")
        renderer.release()


if __name__ == "__main__":
    main()
