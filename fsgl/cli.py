"""`fsgl render | view | export | compare`: a thin layer over the Python API."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence, TypeVar

from fsgl.atomic import check_writable_folder
from fsgl.compare import add_compare_parser, cmd_compare
from fsgl.errors import FsglError
from fsgl.resources import DEFAULT_SCENE
from fsgl.samplers import (DEFAULT_GRID, DEFAULT_SAMPLER, SAMPLERS, check_grid, check_spp_for_grid,
                           get_sampler)
from fsgl.visibility import DEFAULT_VISIBILITY, VISIBILITY_MODES

if TYPE_CHECKING:  # imported where used: `fsgl --help` stays quick
    import numpy as np

    from fsgl.scene import Scene

DEFAULT_OUTPUT = Path("fsgl.png")
OUTPUT_SUFFIXES = (".exr", ".png", ".hdr")
# How long an interrupted render may take to finish its pass and release the GL context
# before the process ends without it (a single long draw call cannot be interrupted).
INTERRUPT_GRACE_S = 1.0
T = TypeVar("T")


def parse_grid(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    try:
        r1, r2 = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected R1xR2 such as 16x64, got {text!r}") from None
    if r1 < 1 or r2 < 1 or r1 * r2 < 2:
        raise argparse.ArgumentTypeError(f"a grid needs at least 2 cells, got {text!r}")
    return r1, r2


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse with fsgl's one-line errors instead of a usage dump."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"fsgl: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fsgl", description=__doc__)
    commands = parser.add_subparsers(dest="command", parser_class=_Parser)

    render = commands.add_parser("render", help="render a scene offscreen to EXR and/or PNG")
    render.add_argument("scene", nargs="?", type=Path, default=None,
                        help="scene TOML (default: the embedded default scene)")
    render.add_argument("--out", type=Path, action="append",
                        help="output .exr (linear) or .png (tonemapped); repeatable (default fsgl.png)")
    render.add_argument("--sampler", default=DEFAULT_SAMPLER, choices=list(SAMPLERS),
                        help=f"sampler (default {DEFAULT_SAMPLER})")
    render.add_argument("--spp", type=_positive_int, default=None,
                        help="M, visibility-tested samples per pixel (default 32; reference 1024)")
    render.add_argument("--grid", type=parse_grid, default=DEFAULT_GRID, help="R1xR2 grid (default 16x64)")
    render.add_argument("--visibility", default=DEFAULT_VISIBILITY, choices=list(VISIBILITY_MODES),
                        help=f"shadow test: exact BVH, voxel march or cube distance map (default {DEFAULT_VISIBILITY})")
    render.add_argument("--voxel-resolution", type=_positive_int, default=None,
                        help="voxels along the scene's longest side for --visibility voxel (default 2048, "
                             "fewer where the grid would exceed 2^27 voxels)")
    render.add_argument("--cube-face-size", type=_positive_int, default=None,
                        help="texels along a distance cube face for --visibility cube (default 256)")
    render.add_argument("--seed", type=int, default=0)
    render.add_argument("--width", type=_positive_int)
    render.add_argument("--height", type=_positive_int)
    render.add_argument("--exposure", type=_finite_float, default=0.0, help="PNG exposure in stops")
    render.add_argument("--env", type=Path, help="environment map, overrides the scene's")
    render.add_argument("--env-rotation", type=_finite_float, help="rotation_deg, overrides the scene's")
    render.add_argument("--env-scale", type=_finite_float, help="scale, overrides the scene's")
    render.add_argument("--quiet", action="store_true", help="no progress bar")

    view = commands.add_parser("view", help="interactive window: samplers one key apart, split view, accumulation")
    view.add_argument("scene", nargs="?", type=Path, default=None,
                      help="scene TOML (default: the embedded default scene)")
    view.add_argument("--sampler", default="fs", choices=list(SAMPLERS),
                      help="sampler shown (the left one in split view; default fs)")
    view.add_argument("--split-sampler", default="brdf", choices=list(SAMPLERS),
                      help="right-hand sampler of the split view (default brdf)")
    view.add_argument("--split", action="store_true", help="start in split view")
    view.add_argument("--spp", type=_positive_int, default=32,
                      help="M per frame, the same for every sampler, reference included (default 32)")
    view.add_argument("--grid", type=parse_grid, default=DEFAULT_GRID, help="R1xR2 grid (default 16x64)")
    view.add_argument("--visibility", default=DEFAULT_VISIBILITY, choices=list(VISIBILITY_MODES),
                      help=f"shadow test (default {DEFAULT_VISIBILITY})")
    view.add_argument("--seed", type=int, default=0)
    view.add_argument("--width", type=_positive_int, help="window width (default: the scene camera's)")
    view.add_argument("--height", type=_positive_int, help="window height (default: the scene camera's)")
    view.add_argument("--scale", type=_finite_float, default=None,
                      help="render size / window size (default 0.5 on llvmpipe and other software "
                           "renderers, else 1)")
    view.add_argument("--exposure", type=_finite_float, default=0.0, help="exposure in stops")
    view.add_argument("--env", type=Path, help="environment map, overrides the scene's")
    view.add_argument("--env-rotation", type=_finite_float, help="rotation_deg, overrides the scene's")
    view.add_argument("--env-scale", type=_finite_float, help="scale, overrides the scene's")
    view.add_argument("--max-frames", type=_positive_int, default=1024,
                      help="stop accumulating after this many frames (default 1024)")
    view.add_argument("--screenshot-dir", type=Path, default=Path("."),
                      help="folder for screenshots (default: the working directory)")
    view.add_argument("--script", type=Path, help="input commands to run (see README, fsgl view)")
    view.add_argument("--inline", action="store_true",
                      help="render on the window's context between events instead of in a worker process")

    export = commands.add_parser("export", help="write the scene for another renderer")
    export.add_argument("format", choices=["mitsuba"])
    export.add_argument("scene", type=Path)
    export.add_argument("out", type=Path, help="output .xml (meshes are written beside it)")
    export.add_argument("--spp", type=_positive_int, default=1024)

    add_compare_parser(commands)
    return parser


class ProgressBar:
    def __init__(self, label: str, enabled: bool) -> None:
        self.label, self.enabled, self.start = label, enabled, time.perf_counter()
        self.open_line = False  # a bar is drawn without its newline

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 1:
            return
        width = 30
        filled = round(width * done / total)
        elapsed = time.perf_counter() - self.start
        end = "\n" if done == total else ""
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] "
                         f"{done}/{total} passes {elapsed:6.1f}s{end}")
        sys.stderr.flush()
        self.open_line = done != total

    def end_line(self) -> None:
        if self.open_line:
            sys.stderr.write("\n")
            self.open_line = False


def _load(scene_path: Path | None, args: argparse.Namespace):
    from dataclasses import replace

    from fsgl.scene import load_scene

    scene = load_scene(scene_path or DEFAULT_SCENE)
    env = scene.environment
    if getattr(args, "env", None) is not None:
        env = replace(env, path=args.env, constant=None)
    if getattr(args, "env_rotation", None) is not None:
        env = replace(env, rotation_deg=args.env_rotation)
    if getattr(args, "env_scale", None) is not None:
        env = replace(env, scale=args.env_scale)
    return scene.with_overrides(width=getattr(args, "width", None), height=getattr(args, "height", None),
                                environment=env)


def cmd_render(args: argparse.Namespace) -> int:
    from fsgl.gl import create_headless_context
    from fsgl.image_io import write_image
    from fsgl.renderer import Renderer, RenderSettings

    outputs = args.out or [DEFAULT_OUTPUT]
    for out in outputs:  # fail before rendering, not after
        if out.suffix.lower() not in OUTPUT_SUFFIXES:
            raise FsglError(f"{out}: unknown output format; use .exr or .png")
        check_writable_folder(out)
    settings = RenderSettings(args.sampler, args.spp, check_grid(args.grid), args.seed, args.visibility)
    check_spp_for_grid(get_sampler(args.sampler), settings.resolved_spp(), settings.grid)
    bar = ProgressBar(args.sampler, not args.quiet)

    def load_and_render(stop: threading.Event) -> tuple[Scene, np.ndarray]:
        def progress(done: int, total: int) -> None:
            bar(done, total)
            if stop.is_set():  # interrupted: end after this pass, releasing the context
                raise KeyboardInterrupt
        scene = _load(args.scene, args)
        ctx = create_headless_context()
        try:
            renderer = Renderer(scene, ctx, **_visibility_options(args))
            try:
                return scene, renderer.render(args.sampler, args.spp, args.grid, args.seed, progress=progress,
                                              visibility=args.visibility)
            finally:
                renderer.release()
        finally:
            ctx.release()
            bar.end_line()

    start = time.perf_counter()
    scene, image = _in_worker(load_and_render)
    seconds = time.perf_counter() - start
    # Written here, in the main thread: an interrupt during a write still removes the
    # temporary file (fsgl.atomic), so an output is whole or absent.
    for out in outputs:
        write_image(out, image, args.exposure)
        print(f"wrote {out} ({scene.camera.width}x{scene.camera.height}, {args.sampler}, "
              f"{args.visibility} visibility, {seconds:.2f} s)")
    return 0


def _visibility_options(args: argparse.Namespace) -> dict[str, int]:
    """Renderer keyword arguments for the visibility options given on the command line."""
    given = {"voxel_resolution": args.voxel_resolution, "cube_face_size": args.cube_face_size}
    return {name: value for name, value in given.items() if value is not None}


def _in_worker(work: Callable[[threading.Event], T]) -> T:
    """``work(stop)`` in a thread while the main thread waits, so that Ctrl-C is prompt.

    Python runs signal handlers in the main thread between bytecodes, so an interrupt
    that arrives during a long OpenGL call would wait for it. Here the main thread only
    waits and sees the interrupt at once; it sets ``stop`` (the work ends after its pass)
    and, if the work has not ended within INTERRUPT_GRACE_S, ends the process without
    it. Nothing is being written then: outputs are written after the work returns.
    """
    stop, done = threading.Event(), threading.Event()
    outcome: dict[str, Any] = {}

    def run() -> None:
        try:
            outcome["value"] = work(stop)
        except BaseException as exc:  # re-raised in the main thread below
            outcome["error"] = exc
        finally:
            done.set()

    # Waiting on an Event, not Thread.join: a join interrupted by a signal can mark a
    # running thread as stopped (CPython 3.11, the bpo-45274 fix).
    threading.Thread(target=run, name="fsgl-render", daemon=True).start()
    try:
        while not done.wait(0.05):
            pass
    except KeyboardInterrupt as interrupt:
        stop.set()
        if not done.wait(INTERRUPT_GRACE_S):
            print("\nfsgl: interrupted", file=sys.stderr, flush=True)
            os._exit(_exit_code(interrupt))
        raise
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that the same clean-up runs; exit status 128 + 15."""

    signum = signal.SIGTERM


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


def _exit_code(interrupt: KeyboardInterrupt) -> int:
    return 128 + int(getattr(interrupt, "signum", signal.SIGINT))


def cmd_view(args: argparse.Namespace) -> int:
    from fsgl.gl.window import display_problem

    problem = display_problem()  # before loading anything
    if problem:
        raise FsglError(problem)
    from fsgl.viewer import Viewer, ViewerOptions
    from fsgl.viewer.script import load_script

    script = load_script(args.script) if args.script is not None else None
    check_grid(args.grid)
    for name in (args.sampler, args.split_sampler):
        check_spp_for_grid(get_sampler(name), args.spp, args.grid)
    options = ViewerOptions(_load(args.scene, args), sampler=args.sampler, split_sampler=args.split_sampler,
                            split=args.split, spp=args.spp, grid=args.grid, seed=args.seed,
                            visibility=args.visibility, exposure=args.exposure, scale=args.scale,
                            max_frames=args.max_frames, script=script, screenshot_dir=args.screenshot_dir,
                            inline=args.inline)
    return Viewer(options).run()


def cmd_export(args: argparse.Namespace) -> int:
    from fsgl.export.mitsuba import export_mitsuba
    from fsgl.scene import load_scene

    export_mitsuba(load_scene(args.scene), args.out, spp=args.spp)
    print(f"wrote {args.out}")
    return 0


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    sys.stderr.write(f"fsgl: warning: {message}\n")


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help")):
        argv = ["render", *argv]  # `fsgl` alone renders the default scene
    args = build_parser().parse_args(argv)
    warnings.showwarning = _one_line_warning
    # Signal handlers can be set only in the main thread; restored for in-process callers.
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        return {"render": cmd_render, "view": cmd_view, "export": cmd_export,
                "compare": cmd_compare}[args.command](args)
    except FsglError as exc:
        print(f"fsgl: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as interrupt:
        print("fsgl: interrupted", file=sys.stderr)
        return _exit_code(interrupt)
    finally:
        if in_main_thread:  # None: a handler not set from Python, i.e. the default
            signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


if __name__ == "__main__":
    sys.exit(main())
