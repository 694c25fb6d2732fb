"""Benchmark the BVH: build time, depth, node count, SAH cost and shadow rays per second,
of fsgl's tree (HLBVH: an SAH tree over Morton clusters, fsgl/visibility/bvh_build.py) and
of Morton splits alone (the linear BVH it replaced: MAX_CLUSTERS = 1), in one run.

    python tools/bench_bvh.py                 # the default scene; 10k, 100k and 1M triangles
    python tools/bench_bvh.py --sizes 100000 --rays 128
    LP_NUM_THREADS=1 python tools/bench_bvh.py   # llvmpipe on one core (steadier numbers)

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout.)

Scenes: the default scene (assets/scenes/default.toml: a ground quad under three objects,
40k triangles; --sizes does not apply), a random soup (small triangles scattered in the
unit cube) and a UV sphere. Shadow rays: from random points of the soup's cube / from just
above uniformly random points of the surfaces, in uniformly random directions (the
default scene: cosine-distributed about the face normal, as a diffuse surface's), tmax =
1e30 (as the renderer traces them), through ``bvh_occluded`` alone. nodes/ray, tris/ray:
interior nodes visited and triangles tested per ray (the kernel built with
BVH_COUNT_VISITS). SAH: the expected node visits and triangle tests of a ray through the
root's box (``Bvh.sah_cost``).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader, create_headless_context
from fsgl.gl.bindings import BINDING_FREE
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import load_scene
from fsgl.visibility import bvh_build
from fsgl.visibility.bvh import Bvh, build_bvh

KERNELS = Path(__file__).resolve().parent.parent / "tests" / "glsl"  # the test kernels

RAY_BINDING, RESULT_BINDING = BINDING_FREE, BINDING_FREE + 1  # tests/glsl/bvh_rays.comp


def random_soup(count: int, rng: np.random.Generator) -> np.ndarray:
    """Triangles of edge ~ 1/cbrt(count) around random centres in the unit cube."""
    size = 2.0 / np.cbrt(count)
    centres = rng.random((count, 1, 3))
    return (centres + (rng.random((count, 3, 3)) - 0.5) * size).astype(np.float32)


def uv_sphere(count: int, rng: np.random.Generator) -> np.ndarray:
    """A unit UV sphere of about ``count`` triangles (the pole rows are degenerate; ``rng``
    is unused: the sphere is deterministic)."""
    rings = max(2, int(np.sqrt(count / 4)))
    segments = 2 * rings
    theta = np.linspace(0.0, np.pi, rings + 1)[:, None]
    phi = np.linspace(0.0, 2 * np.pi, segments + 1)[None, :]
    grid = np.stack(np.broadcast_arrays(np.sin(theta) * np.cos(phi), np.cos(theta),
                                        np.sin(theta) * np.sin(phi)), axis=-1)
    a, b = grid[:-1, :-1], grid[:-1, 1:]
    c, d = grid[1:, :-1], grid[1:, 1:]
    quads = np.concatenate([np.stack([a, c, b], -2), np.stack([b, c, d], -2)])
    return quads.reshape(-1, 3, 3).astype(np.float32)


def default_scene(count: int, rng: np.random.Generator) -> np.ndarray:
    """The default scene's world-space triangles (``count`` and ``rng`` are unused)."""
    return SceneGeometry.from_scene(load_scene(DEFAULT_SCENE)).triangles.astype(np.float32)


SCENES: dict[str, Callable[[int, np.random.Generator], np.ndarray]] = {
    "default": default_scene, "soup": random_soup, "sphere": uv_sphere}
BUILDERS = {"linear": 1, "hlbvh": bvh_build.MAX_CLUSTERS}  # name: MAX_CLUSTERS


def shadow_rays(scene: str, triangles: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 2, 4) float32 rays in the layout of tests/glsl/bvh_rays.comp."""
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    if scene == "soup":
        origins = rng.random((count, 3))
    else:
        corners = triangles.astype(np.float64)
        cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        area = np.linalg.norm(cross, axis=1)
        chosen = rng.choice(len(triangles), size=count, p=area / area.sum())  # uniform on the surface
        picked = corners[chosen]
        u, v = rng.random((2, count, 1))
        flip = u + v > 1
        u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
        points = picked[:, 0] + u * (picked[:, 1] - picked[:, 0]) + v * (picked[:, 2] - picked[:, 0])
        if scene == "sphere":
            origins = points * (1 + 1e-4)  # off the unit sphere's surface, as the renderer offsets
        else:  # off the face along its normal, into the hemisphere above it, cosine-weighted
            normal = cross[chosen] / np.maximum(area[chosen, None], 1e-30)
            origins = points + 1e-4 * normal
            directions = normal + directions
            directions /= np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-30)
    rays = np.zeros((count, 2, 4), np.float32)
    rays[:, 0, :3], rays[:, 0, 3], rays[:, 1, :3] = origins, 1e30, directions
    return rays


@dataclass
class TraceRate:
    per_second: float      # shadow rays per wall-clock second
    per_cpu_second: float  # per second of this process's CPU time (llvmpipe's threads included)
    occluded: float        # fraction of the rays that hit something
    nodes: float           # interior nodes visited per ray (a counting build of the kernel)
    triangles: float       # triangles tested per ray


def trace_rate(loader: ShaderLoader, bvh: Bvh, rays: np.ndarray, repeats: int) -> TraceRate:
    """How fast ``bvh_occluded`` traces ``rays`` on the loader's GL context, and how much
    of the tree it visits (from a second build of the kernel that counts, untimed).

    On a shared machine the CPU-time rate is the steadier one: it does not count the time
    other processes held the cores."""
    ctx = loader.ctx
    textures = bvh.upload(ctx)
    kernel = str(KERNELS / "bvh_rays.comp")
    timed = loader.compute(kernel, defines={"CLOSEST_HIT": 0, **textures.defines})
    counting = loader.compute(kernel, defines={"CLOSEST_HIT": 0, "BVH_COUNT_VISITS": 1, **textures.defines})
    ray_buffer = ctx.buffer(rays.tobytes())
    results = ctx.buffer(reserve=len(rays) * 16)
    groups = (len(rays) + 63) // 64
    try:
        textures.bind(timed)
        textures.bind(counting)
        ray_buffer.bind_to_storage_buffer(RAY_BINDING)
        results.bind_to_storage_buffer(RESULT_BINDING)
        counting["ray_count"] = timed["ray_count"] = len(rays)
        counting.run(groups)
        counts = np.frombuffer(results.read(), np.float32).reshape(-1, 4)
        timed.run(groups)  # llvmpipe compiles the kernel on the first dispatch
        ctx.finish()
        start, cpu_start = time.perf_counter(), time.process_time()
        for _ in range(repeats):
            timed.run(groups)
        ctx.finish()
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    finally:
        for resource in (textures, ray_buffer, results):  # the programs: the loader's cache owns them
            resource.release()
    traced = repeats * len(rays)
    return TraceRate(traced / elapsed, traced / cpu, float(counts[:, 0].mean()),
                     float(counts[:, 1].mean()), float(counts[:, 2].mean()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--rays", type=int, default=256, help="trace RAYS x RAYS shadow rays (0: skip)")
    parser.add_argument("--trace-all", action="store_true", help="trace for every size, not only the largest")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()

    rng = np.random.default_rng(0)
    loader = ShaderLoader(create_headless_context()) if args.rays else None
    print(f"{'scene':8} {'triangles':>10} {'tree':>7} {'build s':>8} {'depth':>6} {'nodes':>9} {'SAH':>7} "
          f"{'Mrays/s':>8} {'Mrays/cpu-s':>11} {'occluded':>9} {'nodes/ray':>9} {'tris/ray':>8}")
    for scene, make in SCENES.items():
        for size in args.sizes[:1] if scene == "default" else args.sizes:
            triangles = make(size, rng)
            rays = shadow_rays(scene, triangles, args.rays ** 2, rng) if args.rays else None
            for tree, clusters in BUILDERS.items():
                bvh_build.MAX_CLUSTERS = clusters
                start = time.perf_counter()
                bvh = build_bvh(triangles)
                build_s = time.perf_counter() - start
                row = (f"{scene:8} {len(triangles):10d} {tree:>7} {build_s:8.3f} {bvh.depth:6d} {bvh.node_count:9d} "
                       f"{bvh.sah_cost():7.2f}")
                if loader is not None and (args.trace_all or scene == "default" or size == max(args.sizes)):
                    rate = trace_rate(loader, bvh, rays, args.repeats)
                    row += (f" {rate.per_second / 1e6:8.3f} {rate.per_cpu_second / 1e6:11.3f} {rate.occluded:9.2f}"
                            f" {rate.nodes:9.1f} {rate.triangles:8.1f}")
                print(row, flush=True)
        bvh_build.MAX_CLUSTERS = BUILDERS["hlbvh"]


if __name__ == "__main__":
    main()
