"""Render time of the default scene per sampler, as ratios to `brdf` measured in one run.

    python tools/bench_samplers.py [--width 512 --height 384 --spp 32 --repeats 3]

Each sampler's shader is compiled by an untimed warm-up render; the figure is the median
of the repeats (wall clock around Renderer.render, which reads the image back, so the
GL work is finished). The machine is shared: compare ratios, not seconds across runs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path

from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.sampling import SAMPLERS
from fsgl.scene import load_scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--env", type=Path, default=None)
    parser.add_argument("--width", type=int, default=512)
    parser.add_argument("--height", type=int, default=384)
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--reference-spp", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scene = load_scene(args.scene)
    env = scene.environment if args.env is None else replace(scene.environment, path=args.env)
    renderer = Renderer(scene.with_overrides(width=args.width, height=args.height, environment=env))
    seconds: dict[str, float] = {}
    for name in SAMPLERS:
        spp = args.reference_spp if name == "reference" else args.spp
        renderer.render(name, spp=min(spp, 64))  # compile the shader, untimed
        times = []
        for repeat in range(args.repeats):
            start = time.perf_counter()
            renderer.render(name, spp=spp, seed=repeat)
            times.append(time.perf_counter() - start)
        seconds[name] = statistics.median(times)
    renderer.release()
    print(f"default scene {args.width}x{args.height}, M = {args.spp} (reference {args.reference_spp})")
    print(f"{'sampler':<14} {'seconds':>8} {'x brdf':>7}")
    for name, value in seconds.items():
        print(f"{name:<14} {value:>8.2f} {value / seconds['brdf']:>7.2f}")


if __name__ == "__main__":
    main()
