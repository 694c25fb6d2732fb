"""Every sampler × map × M: relative MSE against `reference` and render time, in one run.

    python tools/sampler_table.py [--width 128 --height 96 --spp 8,32,128 --seeds 4]
                                  [--samplers ...] [--maps clear_sky,interior,...] [--cache DIR]
                                  [--scene assets/scenes/glossy.toml] [--by-object]

The default scene (or --scene, e.g. the glossy one) under each map in assets/env (or --maps); the error is fsgl.metrics'
relative MSE over the interior pixels against `reference` at --reference-spp, averaged
over --seeds seeds (one for the deterministic samplers); the time is the median wall time
of those renders (after an untimed first render compiles the shader). Columns:

- ``x mis``: the error over `mis`'s at the same M;
- with --by-object, one row per object of the scene (all its covered pixels) after the
  whole image's, e.g. per material of the glossy scene;
- ``equal time``: the error it would reach in `mis`'s time at that M, over `mis`'s,
  (err · t) / (err_mis · t_mis): an unbiased sampler's error falls as 1/time; blank for
  the deterministic samplers, whose error is mostly bias and does not fall.

References are cached in --cache (keyed by map, size and M) so that reruns are quick.
The machine may be shared: compare the ratios of one run, not seconds across runs.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from fsgl.defaults import COMPARE_REFERENCE_SPP
from fsgl.metrics import interior_mask
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.sampling import SAMPLERS
from fsgl.scene import load_scene

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_errors import timed_errors_by_mask  # noqa: E402


def reference_image(renderer: Renderer, cache: Path | None, key: str, spp: int) -> np.ndarray:
    path = None if cache is None else cache / f"reference-{key}-m{spp}.npy"
    if path is not None and path.exists():
        return np.load(path)
    image = renderer.render("reference", spp=spp, pixel_filter="center")  # the samplers' own pixel filter
    if path is not None:
        cache.mkdir(parents=True, exist_ok=True)
        np.save(path, image)
    return image


def measure(renderer: Renderer, sampler: str, spp: int, seeds: int, reference: np.ndarray,
            masks: dict[str, np.ndarray]) -> tuple[dict[str, float], float]:
    """(mean relative MSE per mask, median seconds) of ``seeds`` renders (one if deterministic)."""
    return timed_errors_by_mask(lambda seed: renderer.render(sampler, spp=spp, seed=seed),
                                seeds if SAMPLERS[sampler].random else 1, reference, masks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--width", type=int, default=128)
    parser.add_argument("--height", type=int, default=96)
    parser.add_argument("--spp", default="8,32,128", help="comma-separated M")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--samplers", default=",".join(s for s in SAMPLERS if s != "reference"))
    parser.add_argument("--maps", default=",".join(sorted(p.stem for p in (ASSETS_DIR / "env").glob("*.exr"))))
    parser.add_argument("--reference-spp", type=int, default=COMPARE_REFERENCE_SPP)
    parser.add_argument("--cache", type=Path, default=None, help="folder for the reference images")
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE, help="the scene file (default: the default scene)")
    parser.add_argument("--by-object", action="store_true", help="also a row per object (its covered pixels)")
    args = parser.parse_args()
    samplers = args.samplers.split(",")
    if "mis" not in samplers:
        samplers.insert(0, "mis")  # the ratios' denominator
    spps = [int(m) for m in args.spp.split(",")]
    base = load_scene(args.scene).with_overrides(width=args.width, height=args.height)
    print(f"{args.scene.stem} scene {args.width}x{args.height}, reference M = {args.reference_spp}, "
          f"{args.seeds} seeds per random sampler")
    print(f"{'map':<10} {'M':>4} {'sampler':<14} {'rel MSE':>9} {'seconds':>8} {'x mis':>7} {'equal time':>10}")
    for name in args.maps.split(","):
        scene = base.with_overrides(environment=replace(base.environment, path=ASSETS_DIR / "env" / f"{name}.exr"))
        renderer = Renderer(scene)
        gbuffer = renderer.gbuffer()
        normal = gbuffer.read("normal")
        mask = interior_mask(gbuffer.read("position")[..., 3] > 0, normal[..., 3], normal[..., :3])
        masks = {"": mask}
        if args.by_object:
            # Every covered pixel of the object: a thin one (the knot at 128x96) has almost no
            # interior pixels, and anti-aliasing keeps its edges from dominating.
            covered, objects = gbuffer.read("position")[..., 3] > 0, gbuffer.read("geometric")[..., 3]
            masks.update({obj.name: covered & (objects == k) for k, obj in enumerate(scene.objects)})
        reference = reference_image(renderer, args.cache, f"{args.scene.stem}-{name}-{args.width}x{args.height}", args.reference_spp)
        for spp in spps:
            rows = {s: measure(renderer, s, spp, args.seeds, reference, masks) for s in samplers}
            mis_errors, mis_seconds = rows["mis"]
            for part in masks:
                for sampler, (errors, seconds) in rows.items():
                    error, mis_error = errors[part], mis_errors[part]
                    equal_time = (f"{error * seconds / (mis_error * mis_seconds):>10.2f}"
                                  if SAMPLERS[sampler].random else f"{'':>10}")
                    label = sampler if not part else f"{sampler} ({part})"
                    print(f"{name:<10} {spp:>4} {label:<14} {error:>9.2e} {seconds:>8.2f} "
                          f"{error / mis_error:>7.2f} {equal_time}", flush=True)
        renderer.release()


if __name__ == "__main__":
    main()
