"""Frame time of `fsgl view` per sampler: ms per accumulated frame, one run.

A viewer frame is ``Renderer.render(sampler, M, grid, seed, camera, visibility, frame=k)``
(its worker process does exactly this on a headless context), so this times that call
for frames 1..N after a warm-up frame 0 (which also compiles the sampler's shaders).
The default size is what `fsgl view` renders for its default 512x384 window on a
software renderer (scale 0.5: 256x192); add --size 512x384 for scale 1.

    python tools/bench_viewer.py [--size 256x192] [--size 512x384] [--frames 2] [--spp 32]
"""

from __future__ import annotations

import argparse
import statistics
import time

from fsgl.gl import create_headless_context
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.sampling import SAMPLERS
from fsgl.scene import load_scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", action="append", help="WxH render size (repeatable; default 256x192)")
    parser.add_argument("--frames", type=int, default=2, help="timed frames per sampler after the warm-up")
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--visibility", default="exact")
    parser.add_argument("--samplers", default=",".join(SAMPLERS))
    args = parser.parse_args()
    ctx = create_headless_context()
    scene = load_scene(DEFAULT_SCENE)
    renderer = Renderer(scene, ctx)
    print(f"{ctx.info['GL_RENDERER']}; default scene, M={args.spp}, grid 16x64, {args.visibility} visibility; "
          f"median of {args.frames} frames after a warm-up frame")
    for size in args.size or ["256x192"]:
        width, height = (int(v) for v in size.lower().split("x"))
        camera = scene.camera.__class__(scene.camera.eye, scene.camera.target, scene.camera.up,
                                        scene.camera.fov_y, width, height)
        print(f"\n{width}x{height}")
        print(f"{'sampler':<15}{'ms/frame':>10}{'warm-up ms':>12}")
        for sampler in args.samplers.split(","):
            times = []
            for frame in range(args.frames + 1):
                start = time.perf_counter()
                renderer.render(sampler, args.spp, camera=camera, visibility=args.visibility, frame=frame)
                times.append(time.perf_counter() - start)
            print(f"{sampler:<15}{statistics.median(times[1:]) * 1000:>10.0f}{times[0] * 1000:>12.0f}", flush=True)
    renderer.release()
    ctx.release()


if __name__ == "__main__":
    main()
