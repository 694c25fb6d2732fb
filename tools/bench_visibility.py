"""Time and error of each visibility mode, on the default scene and on a 1M-triangle one.

    python tools/bench_visibility.py [--width 256 --height 192 --sampler mis --spp 32]
                                     [--repeats 3] [--modes exact,voxel,cube]
                                     [--big-triangles 1000000] [--voxel-resolution 2048]

Scenes: `default` (assets/scenes/default.toml) and `knot-1M`, the default scene with its
torus knot re-tessellated to about --big-triangles triangles (tools/make_meshes.py's knot
with more segments), so that the shadows are the same and only the triangle count grows.

Per scene and mode it prints:
- build: the seconds to build the mode's structure (the BVH on the CPU, the voxel
  pyramid or the distance maps on the GPU), once per scene;
- frame: the median seconds of a lighting frame (Renderer.render, G-buffer included)
  after an untimed warm-up; visibility: frame minus the same frame rendered with no
  shadow test at all (VISIBILITY_NONE), i.e. the time of the visibility work per frame;
- the image error against `exact` with the same sampler, seed and samples, so that the
  difference is visibility alone: relative MSE and the fraction of pixels whose value
  changes by more than 5% (fsgl.metrics.changed_fraction).
The machine is shared: compare figures measured in one run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from fsgl.errors import FsglError
from fsgl.mesh import Mesh
from fsgl.metrics import changed_fraction, relative_mse
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Scene, load_scene
from fsgl.visibility import DEFAULT_VOXEL_RESOLUTION, MODES as VISIBILITY_MODES

sys.path.insert(0, str(Path(__file__).resolve().parent))
import make_meshes  # noqa: E402  (tools/make_meshes.py: the default scene's knot)


def dense_knot_scene(scene: Scene, triangles: int) -> Scene:
    """The scene with its object named `knot` re-tessellated to about ``triangles`` (at
    least 640): 128 segments around the tube from 164k triangles on, fewer below."""
    around = min(128, max(8, math.isqrt(triangles // 10)))
    make_meshes.KNOT_SEGMENTS = (max(40, triangles // (2 * around)), around)
    vertices, faces, normals = make_meshes.torus_knot()
    knot = Mesh.create(vertices.astype(np.float32), faces, normals.astype(np.float32), source="dense knot")
    objects = tuple(replace(o, mesh=knot) if o.name == "knot" else o for o in scene.objects)
    return replace(scene, objects=objects)


def timed(work, repeats: int) -> float:
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds)


def bench_scene(name: str, scene: Scene, args: argparse.Namespace) -> None:
    renderer = Renderer(scene, voxel_resolution=args.voxel_resolution)
    triangles = len(renderer.geometry.mesh.faces)
    print(f"\n{name}: {triangles} triangles, {args.width}x{args.height}, {args.sampler} M={args.spp}")
    render = lambda mode: renderer.render(args.sampler, args.spp, visibility=mode)  # noqa: E731
    renderer.shadow_test = False  # fsgl.visibility.none
    render("exact")  # compile, untimed
    no_shadows = timed(lambda: render("exact"), args.repeats)
    renderer.shadow_test = True
    print(f"  no shadow test: frame {no_shadows:.3f} s")
    exact = render("exact")
    print(f"  {'mode':6} {'build s':>8} {'frame s':>8} {'visib. s':>9} {'ratio':>6} {'relMSE':>9} {'>5% px':>7}")
    visibility_time: dict[str, float] = {}
    for mode in args.modes:
        start = time.perf_counter()
        try:
            if mode == "exact":  # the Renderer built it already; time a rebuild
                VISIBILITY_MODES[mode].build(renderer.ctx, renderer.loader, renderer.geometry,
                                             renderer.visibility_options).release()
            else:
                renderer.visibility_structure(mode)
        except FsglError as exc:
            print(f"  {mode:6} {exc}")
            continue
        build = time.perf_counter() - start
        image = render(mode)  # compile, untimed
        frame = timed(lambda: render(mode), args.repeats)
        visibility_time[mode] = frame - no_shadows
        ratio = visibility_time[mode] / max(visibility_time.get("exact", visibility_time[mode]), 1e-9)
        print(f"  {mode:6} {build:8.3f} {frame:8.3f} {visibility_time[mode]:9.3f} {ratio:6.2f} "
              f"{relative_mse(image, exact):9.2e} {changed_fraction(image, exact):7.3f}")
    renderer.release()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--width", type=int, default=256)
    parser.add_argument("--height", type=int, default=192)
    parser.add_argument("--sampler", default="mis")
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--modes", type=lambda text: text.split(","), default=list(VISIBILITY_MODES))
    parser.add_argument("--big-triangles", type=int, default=1_000_000)
    parser.add_argument("--voxel-resolution", type=int, default=DEFAULT_VOXEL_RESOLUTION)
    parser.add_argument("--scenes", type=lambda text: text.split(","), default=["default", "knot-1M"])
    args = parser.parse_args()
    scene = load_scene(DEFAULT_SCENE)
    scene = scene.with_overrides(width=args.width, height=args.height)
    for name in args.scenes:
        bench_scene(name, scene if name == "default" else dense_knot_scene(scene, args.big_triangles), args)


if __name__ == "__main__":
    main()
