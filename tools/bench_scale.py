"""Cost of a render against image size, M, grid size and triangle count: tables and a log-log plot.

    python tools/bench_scale.py [--plot docs/figures/scale.png] [--repeats 3]
                                [--samplers fs-mis,mis] [--sizes 64x48,128x96,256x192,512x384]
                                [--spp 8,16,32,64,128] [--grids 8x32,16x64,32x128]
                                [--triangles 1000,10000,100000,1000000,5000000]

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout;
the plot needs matplotlib, fsgl's `compare` extra.)

Every point is the median wall time of ``Renderer.render`` (G-buffer, lighting, read-back)
over --repeats renders after an untimed first one that compiles the shaders, on the
default scene (assets/scenes/default.toml) with `exact` visibility. Each sweep varies one
quantity and holds the others at the base, 128x96, M = 32, grid 16x64:

- image: the image sizes of --sizes;
- M: the sample counts of --spp;
- grid: the grids of --grids (`fs-mis` scans cells of 4x4 grid cells; `mis` takes no
  grid, so its line is flat: the noise of the measure);
- triangles: the default scene with its knot re-tessellated to each of --triangles
  (tools/bench_visibility.py's dense_knot_scene; the ground, sphere and box add 9,010),
  rendered at --triangle-size (default 64x48), with the seconds to build the Renderer
  (scene geometry, BVH, passes) besides.

Each table ends with the exponent of a power law fitted to its times (the slope of the
log-log line): 1 is linear, 0 flat. The figure draws the four sweeps side by side. The
machine may be shared: compare the figures of one run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable

import moderngl
import numpy as np

from fsgl.arguments import parse_grid, parse_spp_list, positive_int
from fsgl.atomic import write_atomically
from fsgl.defaults import DEFAULT_GRID
from fsgl.errors import FsglError
from fsgl.gl import create_headless_context
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.sampling import SAMPLERS
from fsgl.scene import Scene, load_scene

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_visibility import dense_knot_scene  # noqa: E402  (the knot at any triangle count)

BASE_SIZE = (128, 96)
BASE_SPP = 32


@dataclass
class Sweep:
    """Seconds per render of each sampler at each value of one quantity."""

    name: str                 # the table's first column and the panel's title
    axis: str                 # what x counts (the plot's x label)
    labels: list[str] = field(default_factory=list)  # each point's value as written, e.g. "64x48"
    x: list[float] = field(default_factory=list)     # ... as a number: pixels, M, cells, triangles
    seconds: dict[str, list[float]] = field(default_factory=dict)  # sampler -> per point (NaN: not run)
    extra: dict[str, list[float]] = field(default_factory=dict)    # further columns, e.g. build seconds

    def add(self, label: str, x: float, seconds: dict[str, float], **extra: float) -> None:
        self.labels.append(label)
        self.x.append(x)
        for sampler in [*self.seconds, *(name for name in seconds if name not in self.seconds)]:
            self.seconds.setdefault(sampler, [float("nan")] * (len(self.x) - 1)).append(
                seconds.get(sampler, float("nan")))
        for name, value in extra.items():
            self.extra.setdefault(name, []).append(value)

    def table(self) -> str:
        """The sweep as a markdown table, with the fitted exponent of each column."""
        columns = {f"{sampler} s": values for sampler, values in self.seconds.items()} | self.extra
        lines = [f"| {self.name} | {self.axis} | " + " | ".join(columns) + " |",
                 "|---|---:|" + "---:|" * len(columns)]
        for i, label in enumerate(self.labels):
            cells = " | ".join(_seconds(values[i]) for values in columns.values())
            lines.append(f"| {label} | {self.x[i]:,.0f} | {cells} |")
        lines.append("| exponent | | " + " | ".join(f"{power_law_exponent(self.x, v):.2f}" for v in columns.values())
                     + " |")
        return "\n".join(lines)


def _seconds(value: float) -> str:
    return "" if np.isnan(value) else f"{value:.3f}"


def power_law_exponent(x: list[float], y: list[float]) -> float:
    """The slope of the least-squares line through (log x, log y), over the finite points."""
    points = [(a, b) for a, b in zip(x, y) if b > 0 and np.isfinite(b)]
    if len(points) < 2:
        return float("nan")
    logs = np.log(np.array(points))
    return float(np.polyfit(logs[:, 0], logs[:, 1], 1)[0])


def render_seconds(renderer: Renderer, sampler: str, repeats: int, **settings: object) -> float:
    """Median wall seconds of a render, after an untimed one (which compiles its shaders)."""
    renderer.render(sampler, **settings)
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        renderer.render(sampler, **settings)
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds)


def sweep_over(renderer: Renderer, args: argparse.Namespace, name: str, axis: str,
               points: Iterable[tuple[str, float, dict[str, Any]]]) -> Sweep:
    """One sweep: for each (label, x, render settings), every sampler's render seconds."""
    sweep = Sweep(name, axis)
    for label, x, settings in points:
        sweep.add(label, x, {sampler: render_seconds(renderer, sampler, args.repeats, **settings)
                             for sampler in args.samplers})
        progress(sweep)
    return sweep


def sweep_image(renderer: Renderer, args: argparse.Namespace) -> Sweep:
    return sweep_over(renderer, args, "image", "pixels", (
        (f"{w}x{h}", w * h, {"spp": BASE_SPP, "camera": replace(renderer.scene.camera, width=w, height=h)})
        for w, h in args.sizes))


def sweep_spp(renderer: Renderer, args: argparse.Namespace) -> Sweep:
    return sweep_over(renderer, args, "M", "samples per pixel", ((str(m), m, {"spp": m}) for m in args.spp))


def sweep_grid(renderer: Renderer, args: argparse.Namespace) -> Sweep:
    return sweep_over(renderer, args, "grid", "cells", (
        (f"{r1}x{r2}", r1 * r2, {"spp": BASE_SPP, "grid": (r1, r2)}) for r1, r2 in args.grids))


def sweep_triangles(scene: Scene, ctx: moderngl.Context, args: argparse.Namespace) -> Sweep:
    sweep = Sweep("knot triangles", "scene triangles")
    width, height = args.triangle_size
    for knot_triangles in args.triangles:
        dense = dense_knot_scene(scene, knot_triangles).with_overrides(width=width, height=height)
        start = time.perf_counter()
        renderer = Renderer(dense, ctx)
        build = time.perf_counter() - start
        try:
            seconds = {sampler: render_seconds(renderer, sampler, args.repeats, spp=BASE_SPP)
                       for sampler in args.samplers}
            triangles = len(renderer.geometry.mesh.faces)
        finally:
            renderer.release()
        sweep.add(f"{knot_triangles:,}", triangles, seconds, **{"Renderer build s": build})
        progress(sweep)
    return sweep


def progress(sweep: Sweep) -> None:
    times = ", ".join(f"{sampler} {_seconds(values[-1])} s" for sampler, values in sweep.seconds.items())
    print(f"  {sweep.name} {sweep.labels[-1]}: {times}", flush=True)


def write_plot(sweeps: list[Sweep], path: Path) -> None:
    """The sweeps side by side, seconds against each quantity, both axes logarithmic."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import NullFormatter
    except ImportError:
        raise FsglError("the plot needs matplotlib (pip install 'fsgl[compare]'), or leave out --plot") from None
    figure = Figure(figsize=(3.0 * len(sweeps), 3.0), dpi=120, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(sweeps), sharey=True, squeeze=False)[0]
    for ax, sweep in zip(axes, sweeps):
        for sampler, values in sweep.seconds.items():
            ax.plot(sweep.x, values, marker="o", label=sampler)
        for name, values in sweep.extra.items():
            ax.plot(sweep.x, values, marker="s", linestyle="--", color="grey", label=name.removesuffix(" s"))
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):  # labels at the decades only: sweeps of 1 to 3 decades
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(sweep.axis)
        ax.set_title(sweep.name)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("seconds per render")
    write_atomically(path, lambda tmp: figure.savefig(tmp, format="png"))


def parse_sizes(text: str) -> list[tuple[int, int]]:
    return [parse_grid(part) for part in text.split(",")]  # WxH reads as R1xR2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samplers", type=lambda text: text.split(","), default=["fs-mis", "mis"])
    parser.add_argument("--sizes", type=parse_sizes, default=parse_sizes("64x48,128x96,256x192,512x384"))
    parser.add_argument("--spp", type=parse_spp_list, default=(8, 16, 32, 64, 128))
    parser.add_argument("--grids", type=lambda text: [parse_grid(part) for part in text.split(",")],
                        default=[(8, 32), DEFAULT_GRID, (32, 128)])
    parser.add_argument("--triangles", type=lambda text: [positive_int(part) for part in text.split(",")],
                        default=[1_000, 10_000, 100_000, 1_000_000, 5_000_000])
    parser.add_argument("--triangle-size", type=parse_grid, default=(64, 48), help="WxH of the triangle sweep")
    parser.add_argument("--repeats", type=positive_int, default=3)
    parser.add_argument("--plot", type=Path, default=Path("docs/figures/scale.png"), help="the figure (PNG)")
    args = parser.parse_args()
    unknown = [name for name in args.samplers if name not in SAMPLERS]
    if unknown:
        parser.error(f"unknown sampler {unknown[0]!r}")

    scene = load_scene(DEFAULT_SCENE).with_overrides(width=BASE_SIZE[0], height=BASE_SIZE[1])
    ctx = create_headless_context()
    print(f"{ctx.info['GL_RENDERER']}; median of {args.repeats} renders after an untimed one, `exact` visibility",
          flush=True)
    renderer = Renderer(scene, ctx)
    try:
        sweeps = [sweep_image(renderer, args), sweep_spp(renderer, args), sweep_grid(renderer, args)]
    finally:
        renderer.release()
    sweeps.append(sweep_triangles(scene, ctx, args))
    bases = {"image": f"M = {BASE_SPP}, grid {DEFAULT_GRID[0]}x{DEFAULT_GRID[1]}",
             "M": f"{BASE_SIZE[0]}x{BASE_SIZE[1]}, grid {DEFAULT_GRID[0]}x{DEFAULT_GRID[1]}",
             "grid": f"{BASE_SIZE[0]}x{BASE_SIZE[1]}, M = {BASE_SPP}",
             "knot triangles": f"{args.triangle_size[0]}x{args.triangle_size[1]}, M = {BASE_SPP}"}
    for sweep in sweeps:
        print(f"\n{sweep.name} ({bases[sweep.name]}):\n{sweep.table()}")
    write_plot(sweeps, args.plot)
    print(f"\nplot: {args.plot}")


if __name__ == "__main__":
    try:
        main()
    except FsglError as exc:
        sys.exit(f"fsgl: {exc}")
