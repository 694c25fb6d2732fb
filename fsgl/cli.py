"""`fsgl render | view | export | compare | info | batch`: a thin layer over the Python API."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Sequence, TypeVar

import numpy as np

from fsgl import __version__
from fsgl.arguments import (EXAMPLES, Parser, add_aa_option, add_environment_options, add_exposure_option, add_gl_options,
                            add_grid_option, add_model_options, add_sampler_option, add_scene_argument,
                            add_seed_option, add_size_options,
                            add_spp_option, add_visibility_option, finite_float, load_scene_argument,
                            parse_aov_list, positive_int)
from fsgl.aovs import AOVS, exr_channels
from fsgl.atomic import check_writable_folder
from fsgl.batch.command import add_batch_parser, cmd_batch
from fsgl.compare.command import add_compare_parser, cmd_compare
from fsgl.defaults import DEFAULT_DRAG_SCALE, DEFAULT_SPP, REFERENCE_SPP
from fsgl.errors import FsglError
from fsgl.export.mitsuba import DEFAULT_SPP as MITSUBA_SPP, export_mitsuba
from fsgl.gl import create_headless_context
from fsgl.image_io import check_alpha_output, check_channels_output, write_image
from fsgl.info import add_info_parser, cmd_info
from fsgl.model import load_scene
from fsgl.progress import Progress
from fsgl.renderer import Renderer
from fsgl.render_hooks import RenderHooks
from fsgl.scene import Scene
from fsgl.settings import BACKGROUNDS, RenderSettings, check_aa

DEFAULT_OUTPUT = Path("fsgl.png")
OUTPUT_SUFFIXES = (".exr", ".png", ".hdr")
# How long an interrupted render may take to finish its pass and release the GL context
# before the process ends without it (a single long draw call cannot be interrupted).
INTERRUPT_GRACE_S = 1.0
T = TypeVar("T")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="fsgl", examples=EXAMPLES["fsgl"], description=(
        "Render scenes (diffuse, conductor and glTF metallic-roughness surfaces) lit by an HDR "
        "environment map, with shadows, using the "
        "Floyd-Steinberg importance sampler of Szirmay-Kalos and Szecsi, \"Importance sampling "
        "with Floyd-Steinberg halftoning\" (Eurographics 2009), and its rivals."))
    parser.add_argument("--version", action="version", version=f"fsgl {__version__}")
    commands = parser.add_subparsers(dest="command", parser_class=Parser)

    render = commands.add_parser("render", help="render a scene offscreen to EXR and/or PNG",
                                 examples=EXAMPLES["render"])
    add_scene_argument(render)
    render.add_argument("-o", "--out", type=Path, action="append",
                        help="output .exr (linear) or .png (tonemapped); repeatable (default fsgl.png)")
    render.add_argument("--aov", type=parse_aov_list, default=(), metavar="NAMES",
                        help=f"also write these G-buffer AOVs as named channels of the .exr outputs, "
                             f"comma-separated: {','.join(AOVS)} (docs: AOVs)")
    add_sampler_option(render)
    add_spp_option(render, None, f"M, visibility-tested samples per pixel (default {DEFAULT_SPP}; "
                                 f"reference {REFERENCE_SPP})")
    add_grid_option(render)
    add_visibility_option(render, "shadow test: exact BVH, voxel march or cube distance map")
    render.add_argument("--voxel-resolution", type=positive_int, default=None,
                        help="voxels along the scene's longest side for --visibility voxel (default 2048, "
                             "fewer where the grid would exceed 2^27 voxels)")
    render.add_argument("--cube-face-size", type=positive_int, default=None,
                        help="texels along a distance cube face for --visibility cube (default 256)")
    add_seed_option(render)
    add_aa_option(render)
    render.add_argument("--background", choices=BACKGROUNDS, default=BACKGROUNDS[0],
                        help="environment: the sky where no object is (RGB); transparent: RGBA with "
                             "premultiplied colour and alpha = coverage, no sky, no ground (a backdrop)")
    add_size_options(render)
    add_exposure_option(render, "PNG exposure")
    add_environment_options(render)
    add_gl_options(render)
    render.add_argument("--quiet", action="store_true", help="no progress (a bar on a terminal, else a final line)")

    view = commands.add_parser("view", help="interactive window: samplers one key apart, split view, accumulation",
                               examples=EXAMPLES["view"])
    add_scene_argument(view)
    add_sampler_option(view, "sampler shown, the left one in split view")
    add_sampler_option(view, "right-hand sampler of the split view", "--split-sampler", "brdf")
    view.add_argument("--split", action="store_true", help="start in split view")
    add_spp_option(view, DEFAULT_SPP,
                   f"M per frame, the same for every sampler, reference included (default {DEFAULT_SPP})")
    add_grid_option(view)
    add_visibility_option(view)
    add_seed_option(view)
    add_aa_option(view, "edge pixels are box-filtered over N sub-pixel positions per frame, and "
                        "accumulated frames move every pixel's sample over its box")
    add_size_options(view, "window")
    view.add_argument("--scale", type=finite_float, default=None,
                      help="render size / window size (default 0.5 on llvmpipe and other software "
                           "renderers, else 1)")
    view.add_argument("--drag-scale", type=finite_float, default=DEFAULT_DRAG_SCALE,
                      help=f"times --scale while an orbit or pan drag goes on; full scale from its release "
                           f"(default {DEFAULT_DRAG_SCALE:g}; 1: no change)")
    add_exposure_option(view)
    add_environment_options(view)
    view.add_argument("--max-frames", type=positive_int, default=1024,
                      help="stop accumulating after this many frames (default 1024)")
    view.add_argument("--screenshot-dir", type=Path, default=Path("."),
                      help="folder for screenshots (default: the working directory)")
    view.add_argument("--script", type=Path, help="input commands to run, one a line (docs/guide/viewer.md)")
    view.add_argument("--inline", action="store_true",
                      help="render on the window's context between events instead of in a worker process")
    add_gl_options(view, "the render process's headless context (not with --inline)")

    export = commands.add_parser("export", help="write the scene for another renderer", examples=EXAMPLES["export"])
    export.add_argument("format", choices=["mitsuba"])
    export.add_argument("scene", type=Path, help="a scene file (.toml) or a model")
    export.add_argument("out", type=Path, help="output .xml (meshes are written beside it)")
    add_model_options(export)
    export.add_argument("--spp", type=positive_int, default=MITSUBA_SPP,
                        help=f"samples per pixel of the Mitsuba render (default {MITSUBA_SPP})")

    add_compare_parser(commands)
    add_info_parser(commands)
    add_batch_parser(commands)
    return parser




def cmd_render(args: argparse.Namespace) -> int:
    outputs = args.out or [DEFAULT_OUTPUT]
    for out in outputs:  # fail before rendering, not after
        if out.suffix.lower() not in OUTPUT_SUFFIXES:
            raise FsglError(f"{out}: unknown output format; use .exr or .png")
        if args.aov:
            check_channels_output(out)
        if args.background != BACKGROUNDS[0]:
            check_alpha_output(out)
        check_writable_folder(out)
    settings = RenderSettings(args.sampler, args.spp, args.grid, args.seed, args.visibility, aa=args.aa,
                              background=args.background).checked()

    def load_and_render(stop: threading.Event) -> tuple[Scene, np.ndarray, dict[str, np.ndarray]]:
        scene = load_scene_argument(args, args.env)
        ctx = create_headless_context(args.gl, args.device)
        try:
            renderer = Renderer(scene, ctx, **_visibility_options(args))
            try:
                with Progress(args.sampler, "pass", quiet=args.quiet) as progress:
                    def on_pass(done: int, total: int) -> None:
                        progress.update(done, total)
                        if stop.is_set():  # interrupted: end after this pass, releasing the context
                            raise KeyboardInterrupt
                    image, aovs = renderer.render_with_aovs(args.aov, settings, hooks=RenderHooks(progress=on_pass))
                return scene, image, aovs
            finally:
                renderer.release()
        finally:
            ctx.release()

    start = time.perf_counter()
    scene, image, aovs = _in_worker(load_and_render)
    seconds = time.perf_counter() - start
    # Written here, in the main thread: an interrupt during a write still removes the
    # temporary file (fsgl.atomic), so an output is whole or absent.
    for out in outputs:
        write_image(out, image, args.exposure, exr_channels(aovs))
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
    if args.inline and (args.gl is not None or args.device is not None):
        raise FsglError("--gl and --device choose the render process's headless context; "
                        "--inline renders on the window's own context")
    # The window modules load glfw's library: imported here, so that the other commands
    # work without it (and without a display).
    from fsgl.gl.window import display_problem

    problem = display_problem()  # before loading anything
    if problem:
        raise FsglError(problem)
    from fsgl.viewer import Viewer, ViewerOptions
    from fsgl.viewer.script import load_script

    script = load_script(args.script) if args.script is not None else None
    for name in (args.sampler, args.split_sampler):
        RenderSettings(name, args.spp, args.grid, args.seed, args.visibility).checked()
    check_aa(args.aa)
    options = ViewerOptions(load_scene_argument(args, args.env), sampler=args.sampler, split_sampler=args.split_sampler,
                            split=args.split, spp=args.spp, grid=args.grid, seed=args.seed,
                            visibility=args.visibility, aa=args.aa, exposure=args.exposure, scale=args.scale,
                            drag_scale=args.drag_scale,
                            max_frames=args.max_frames, script=script, screenshot_dir=args.screenshot_dir,
                            inline=args.inline, gl=args.gl, device=args.device)
    return Viewer(options).run()


def cmd_export(args: argparse.Namespace) -> int:
    export_mitsuba(load_scene(args.scene, ground=not args.no_ground, up=args.up), args.out, spp=args.spp)
    print(f"wrote {args.out}")
    return 0


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    sys.stderr.write(f"fsgl: warning: {message}\n")


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version")):
        argv = ["render", *argv]  # `fsgl` alone renders the default scene
    args = build_parser().parse_args(argv)
    warnings.showwarning = _one_line_warning
    # Signal handlers can be set only in the main thread; restored for in-process callers.
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        return {"render": cmd_render, "view": cmd_view, "export": cmd_export,
                "compare": cmd_compare, "info": cmd_info, "batch": cmd_batch}[args.command](args)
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
