"""Fireflies: the largest pixel of M-sample renders against the reference's largest.

    python tools/bench_fireflies.py [--scene assets/scenes/glossy.toml] [--samplers mis,fs-product]
                                    [--spp 32 --seeds 4 --width 128 --height 96 --cache DIR]

For each map in assets/env, the largest pixel value over --seeds renders of each sampler at
M = --spp, as a multiple of the largest pixel of `reference` at --reference-spp (the same
scene and size). An unbiased sampler whose weights are bounded stays near 1; a firefly, a
rare sample of huge weight, shows as a large multiple. References are cached as
tools/sampler_table.py caches them (--cache), so the two share their files.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from fsgl.defaults import COMPARE_REFERENCE_SPP
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR
from fsgl.scene import load_scene

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sampler_table import reference_image  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", type=Path, default=ASSETS_DIR / "scenes" / "glossy.toml")
    parser.add_argument("--samplers", default="mis,fs-product")
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--width", type=int, default=128)
    parser.add_argument("--height", type=int, default=96)
    parser.add_argument("--maps", default=",".join(sorted(p.stem for p in (ASSETS_DIR / "env").glob("*.exr"))))
    parser.add_argument("--reference-spp", type=int, default=COMPARE_REFERENCE_SPP)
    parser.add_argument("--cache", type=Path, default=None, help="folder for the reference images")
    args = parser.parse_args()
    base = load_scene(args.scene).with_overrides(width=args.width, height=args.height)
    print(f"{args.scene.stem} scene {args.width}x{args.height}: the largest pixel of {args.seeds} renders "
          f"at M = {args.spp} over the reference's largest (M = {args.reference_spp})")
    for name in args.maps.split(","):
        scene = base.with_overrides(environment=replace(base.environment, path=ASSETS_DIR / "env" / f"{name}.exr"))
        renderer = Renderer(scene)
        reference = reference_image(renderer, args.cache, f"{args.scene.stem}-{name}-{args.width}x{args.height}",
                                    args.reference_spp)
        largest = float(reference[..., :3].max())
        ratios = {sampler: max(float(renderer.render(sampler, spp=args.spp, seed=seed)[..., :3].max())
                               for seed in range(args.seeds)) / largest
                  for sampler in args.samplers.split(",")}
        print(f"{name:<10} reference {largest:9.3g}  " + "  ".join(f"{s} {r:.2f}x" for s, r in ratios.items()),
              flush=True)
        renderer.release()


if __name__ == "__main__":
    main()
