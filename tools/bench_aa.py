"""Anti-aliasing (Renderer.render(aa=N)) against a box-filtered reference, as ratios measured in one run.

    python tools/bench_aa.py [--size 512x384] [--samplers fs-product,mis] [--spp 32] [--aa 4]
                             [--reference-spp 2048] [--repeats 3]

A scene (--scene, default assets/scenes/default.toml) or a model file. The reference is the `reference` sampler
with pixel_filter="box" (every pass jittered over the pixel: each pixel's box integral).
Pixels are *edge* pixels where a 4x4 stratified grid of G-buffer samples disagrees
(fsgl.edges.edge_mask, an independent set of positions from the renderer's R2 ones), the
others interior. For each sampler, the relative MSE (fsgl.metrics) on both sets and the
render time (median over --repeats, taken round-robin after an untimed warm-up) of:

- aa=1: centre shading (today's image);
- aa=N: the default, edge pixels shaded at N positions with ceil(M/N) samples each;
- geometry: aa=N with the edge test of geometry alone (coverage, object, normal, depth: the
  test before shading detail -- colour, material, a glossy surface's normal, neighbours --
  counted);
- split: every pixel shaded at N positions with ceil(M/N) samples each (the edge mask
  forced to all pixels), the alternative to MSAA-style edge supersampling.

Ratios are over aa=1's. The machine may be shared: compare ratios of one run.
"""

from __future__ import annotations

import argparse
import statistics
import time
from contextlib import contextmanager, nullcontext
from typing import Callable, Iterator, Sequence

import numpy as np

from fsgl.arguments import parse_grid
from fsgl.defaults import DEFAULT_AA
from fsgl.edges import EDGE_TARGETS, edge_mask
from fsgl.metrics import relative_mse
from fsgl.model import load_scene
from fsgl.passes.edge_pass import EdgePass
from fsgl.passes.gbuffer import GBuffer
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE

EDGE_MASK = EdgePass.mask  # the renderer's own test
GRID_4X4 = [((i + 0.5) / 4 - 0.5, (j + 0.5) / 4 - 0.5) for j in range(4) for i in range(4)]


@contextmanager
def edge_test(test: Callable[[EdgePass, Sequence[GBuffer]], np.ndarray]) -> Iterator[None]:
    """Renders whose edge pixels ``test`` picks from the positions' G-buffers."""
    original = EdgePass.mask
    EdgePass.mask = test  # type: ignore[method-assign]
    try:
        yield
    finally:
        EdgePass.mask = original  # type: ignore[method-assign]


EDGE_TESTS: dict[str, Callable[[EdgePass, Sequence[GBuffer]], np.ndarray]] = {
    "geometry": lambda edge_pass, gbuffers: EDGE_MASK(edge_pass, gbuffers, shading=False),
    "split": lambda edge_pass, gbuffers: np.ones(gbuffers[0].size[::-1], bool),  # every pixel an edge
}


def supersampled_edges(renderer: Renderer) -> np.ndarray:
    """(H, W) bool: pixels whose 4x4 grid of G-buffer samples disagrees."""
    samples = []
    for jitter in GRID_4X4:
        gbuffer = renderer.gbuffer_pass.render(renderer.scene.camera, jitter)
        try:
            samples.append({target: gbuffer.read(target) for target in EDGE_TARGETS})
        finally:
            gbuffer.release()
    return edge_mask(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", default=str(DEFAULT_SCENE), help="a scene file or a model")
    parser.add_argument("--size", type=parse_grid, default=(512, 384))  # the default scene's own
    parser.add_argument("--samplers", default="fs-product,mis")
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--aa", type=int, default=DEFAULT_AA)
    parser.add_argument("--reference-spp", type=int, default=2048)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scene = load_scene(args.scene, width=args.size[0], height=args.size[1])
    renderer = Renderer(scene)
    renderer.gbuffer_cache.max_bytes = 0  # time whole renders, G-buffers included (fsgl.gbuffer_cache)
    reference = renderer.render("reference", args.reference_spp, pixel_filter="box", aa=1)
    edges = supersampled_edges(renderer)
    interior = ~edges
    print(f"{args.scene} {args.size[0]}x{args.size[1]}, M = {args.spp}, N = {args.aa}, reference M = {args.reference_spp} "
          f"(box); edge pixels {edges.mean():.1%} (4x4 G-buffer)")
    variants = {"aa=1": (1, None), f"aa={args.aa}": (args.aa, None), "geometry": (args.aa, "geometry"),
                "split": (args.aa, "split")}

    def run(sampler: str, aa: int, test: str | None) -> tuple[np.ndarray, float]:
        with edge_test(EDGE_TESTS[test]) if test else nullcontext():
            start = time.perf_counter()
            image = renderer.render(sampler, args.spp, aa=aa)
            return image, time.perf_counter() - start

    for sampler in args.samplers.split(","):
        images = {name: run(sampler, *variant)[0] for name, variant in variants.items()}  # warm-up
        times: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(args.repeats):
            for name, variant in variants.items():
                times[name].append(run(sampler, *variant)[1])
        base = {"edge": relative_mse(images["aa=1"], reference, edges),
                "interior": relative_mse(images["aa=1"], reference, interior),
                "time": statistics.median(times["aa=1"])}
        print(f"\n{sampler}: aa=1 relMSE edge {base['edge']:.4g}, interior {base['interior']:.4g}, "
              f"{base['time']:.3f} s")
        print(f"  {'variant':8} {'edge x':>8} {'interior x':>11} {'time x':>8}")
        for name in variants:
            edge = relative_mse(images[name], reference, edges) / base["edge"]
            inner = relative_mse(images[name], reference, interior) / base["interior"]
            seconds = statistics.median(times[name]) / base["time"]
            print(f"  {name:8} {edge:8.3f} {inner:11.3f} {seconds:8.3f}")


if __name__ == "__main__":
    main()
