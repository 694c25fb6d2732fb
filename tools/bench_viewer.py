"""`fsgl view` timings, one run: ms per accumulated frame per sampler, or (--latency) the
time from an input to the first frame of the new settings on screen.

Frame times: a viewer frame is ``Renderer.render(sampler, M, grid, seed, camera,
visibility, frame=k)`` (its worker process does exactly this on a headless context), so
this times that call for frames 1..N after a warm-up frame 0 (which also compiles the
sampler's shaders). The default size is what `fsgl view` renders for its default 512x384
window on a software renderer (scale 0.5: 256x192); add --size 512x384 for scale 1.

    python tools/bench_viewer.py [--size 256x192] [--size 512x384] [--frames 2] [--spp 32]

Latency: runs `fsgl view --script` (the default 512x384 window and scale; needs a display,
e.g. `xvfb-run -a`) and times its screenshots (the modification times of their .json
files). Each scenario waits for a frame, takes a screenshot (t0: the next frame has just
been submitted), gives an input and waits for the first frame of the new settings, then a
screenshot (t1); latency = t1 - t0, so it includes a few ms of writing the screenshot and
up to one 20 ms event wait. The time between the 2nd and 3rd frame at the last settings,
measured in the same run, is printed beside it: on a shared machine compare the ratios.

    xvfb-run -a python tools/bench_viewer.py --latency [--samplers fs,mis] [--repeats 3]

scenarios: `orbit` (one `drag`: press, move and release at once), `key` (switch from the
first sampler to the second and back), `held orbit` (`press`, then a `move` per sample while the button
stays down, the frames at --drag-scale; its last sample is `release`, the full-scale
frame after the drag).
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

WROTE = re.compile(r"^wrote \S+, \S+ and (\S+\.json) \(.*, (\d+x\d+), exposure")
STEADY_FRAME = "wait-frames 2\nscreenshot\nwait-frames 3\nscreenshot\n"  # one frame between the two


def frame_times(args: argparse.Namespace) -> None:
    from fsgl.gl import create_headless_context
    from fsgl.renderer import Renderer
    from fsgl.resources import DEFAULT_SCENE
    from fsgl.scene import load_scene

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


def _sampler_key(name: str) -> str:
    from fsgl.sampling import SAMPLERS
    from fsgl.viewer.keys import SAMPLER_DIGITS

    return SAMPLER_DIGITS[list(SAMPLERS).index(name)]


def _orbit(samplers: list[str], repeats: int) -> str:
    return "wait-frames 1\nscreenshot\n" + "drag left 8 0 1\nwait-frames 1\nscreenshot\n" * repeats


def _key(samplers: list[str], repeats: int) -> str:
    """From the first sampler to the second and back (the frame in flight: the one switched from)."""
    keys = [_sampler_key(samplers[(k + 1) % 2]) for k in range(repeats)]
    return "wait-frames 1\nscreenshot\n" + "".join(f"key {k}\nwait-frames 1\nscreenshot\n" for k in keys)


def _held_orbit(samplers: list[str], repeats: int) -> str:
    moves = "".join(f"move {100 + 8 * k} 100\nwait-frames 1\nscreenshot\n" for k in range(1, repeats + 1))
    return "move 100 100\nwait-frames 1\nscreenshot\npress left\n" + moves + "release left\nwait-frames 1\nscreenshot\n"


SCENARIOS: dict[str, Callable[[list[str], int], str]] = {"orbit": _orbit, "key": _key, "held orbit": _held_orbit}


def run_scenario(script: str, sampler: str, extra: list[str]) -> tuple[list[tuple[float, str]], float]:
    """(seconds since the previous screenshot, render size) of each screenshot after the
    first, and the seconds of a frame at the last settings."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "script.txt"
        path.write_text(script + STEADY_FRAME + "quit\n")
        command = [sys.executable, "-m", "fsgl", "view", "--sampler", sampler, "--script", str(path),
                   "--screenshot-dir", folder, *extra]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise SystemExit(f"fsgl view failed: {result.stderr.strip()}")
        shots = [WROTE.match(line) for line in result.stdout.splitlines()]
        stamps = [(Path(folder, m.group(1)).stat().st_mtime_ns / 1e9, m.group(2)) for m in shots if m]
    samples = [(t1 - t0, size) for (t0, _), (t1, size) in zip(stamps, stamps[1:])]
    return samples[:-2], samples[-1][0]


def latency(args: argparse.Namespace) -> None:
    extra = [f"--drag-scale={args.drag_scale}"] if args.drag_scale is not None else []
    samplers = args.samplers.split(",")
    print(f"input -> first frame of the new settings on screen, ms; default 512x384 window and scale; "
          f"{args.repeats} samples each")
    print(f"{'sampler':<15}{'scenario':<12}{'median':>8}{'max':>8}{'frame':>8}{'ratio':>7}   samples (render size)")
    for name in args.scenarios.split(","):
        # `key` switches between the first two samplers; the others run once per sampler.
        runs = [samplers[:2]] if name == "key" else [[sampler] for sampler in samplers]
        for shown in runs:
            samples, frame = run_scenario(SCENARIOS[name](shown, args.repeats), shown[0], extra)
            ms = [s * 1000 for s, _ in samples]
            median = statistics.median(ms)
            listed = ", ".join(f"{m:.0f} ({size})" for m, (_, size) in zip(ms, samples))
            print(f"{'<->'.join(shown):<15}{name:<12}{median:>8.0f}{max(ms):>8.0f}{frame * 1000:>8.0f}"
                  f"{median / (frame * 1000):>7.2f}   {listed}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", action="append", help="WxH render size (repeatable; default 256x192)")
    parser.add_argument("--frames", type=int, default=2, help="timed frames per sampler after the warm-up")
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--visibility", default="exact")
    parser.add_argument("--samplers", default=None, help="comma-separated (default: all; --latency: fs,mis)")
    parser.add_argument("--latency", action="store_true", help="input-to-frame latency in a window")
    parser.add_argument("--scenarios", default="orbit,key,held orbit", help="--latency: which (comma-separated)")
    parser.add_argument("--repeats", type=int, default=3, help="--latency: samples per scenario")
    parser.add_argument("--drag-scale", type=float, default=None, help="--latency: passed to fsgl view")
    args = parser.parse_args()
    if args.latency:
        args.samplers = args.samplers or "fs,mis"
        latency(args)
    else:
        from fsgl.sampling import SAMPLERS

        args.samplers = args.samplers or ",".join(SAMPLERS)
        frame_times(args)


if __name__ == "__main__":
    main()
