"""`fsgl compare` on the command line: its options and the command."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fsgl.arguments import (EXAMPLES, add_exposure_option, add_gl_options, add_grid_option, add_scene_argument,
                            add_aa_option, add_seed_option, add_size_options, add_spp_option, add_visibility_option,
                            load_scene_argument,
                            parse_spp_list, positive_int)
from fsgl.atomic import create_folder
from fsgl.compare.extras import check_extras
from fsgl.compare.report import format_table, plot_convergence, write_figure, write_json
from fsgl.compare.run import check_environments, check_samplers, compare, convergence, default_samplers
from fsgl.defaults import COMPARE_REFERENCE_SPP, DEFAULT_SPP
from fsgl.gl import create_headless_context
from fsgl.progress import Progress
from fsgl.resources import ASSETS_DIR

DEFAULT_ENVIRONMENTS = (ASSETS_DIR / "env" / "overcast.exr", ASSETS_DIR / "env" / "clear_sky.exr")
DEFAULT_OUT_DIR = Path("out/compare")
DEFAULT_CONVERGENCE_SPP = (8, 16, 32, 64, 128)


def parse_sampler_list(text: str) -> list[str]:
    """``"brdf, fs"`` -> ["brdf", "fs"]; FsglError for unknown or repeated names."""
    return check_samplers([part.strip() for part in text.split(",") if part.strip()])


def add_compare_parser(subparsers: Any) -> None:
    """Add ``compare`` and its options to an argparse subparsers object."""
    default_envs = " ".join(p.name for p in DEFAULT_ENVIRONMENTS)
    parser = subparsers.add_parser(
        "compare", help="samplers against the reference at equal M: figure, table, JSON", examples=EXAMPLES["compare"],
        description="Render a scene with the reference and several samplers at equal M under "
                    "several environment maps; write a figure (compare.png), metrics "
                    "(compare.json, printed as a table) and optionally a convergence plot.")
    add_scene_argument(parser)
    parser.add_argument("--samplers", default=None,
                        help=f"comma-separated samplers (default: {','.join(default_samplers())})")
    parser.add_argument("--env", type=Path, nargs="+", default=None, metavar="MAP",
                        help=f"environment maps, one figure row each; give SCENE before --env "
                             f"(default: {default_envs})")
    add_spp_option(parser, DEFAULT_SPP, f"M, samples per pixel of every sampler (default {DEFAULT_SPP})")
    add_grid_option(parser)
    add_visibility_option(parser, "shadow test of every render, the reference's too")
    add_aa_option(parser, "edge pixels of every render, the reference's too, are box-filtered over N positions")
    parser.add_argument("--reference-spp", type=positive_int, default=COMPARE_REFERENCE_SPP,
                        help=f"samples per pixel of the reference (default {COMPARE_REFERENCE_SPP})")
    add_size_options(parser)
    add_seed_option(parser)
    parser.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR,
                        help=f"output folder, created if missing (default {DEFAULT_OUT_DIR})")
    parser.add_argument("--convergence", type=parse_spp_list, default=None, metavar="M,M,...",
                        help="also plot error against these M (e.g. "
                             f"{','.join(map(str, DEFAULT_CONVERGENCE_SPP))}): convergence.png/.json")
    add_exposure_option(parser, "figure exposure")
    parser.add_argument("--error-map", choices=["relative", "flip"], default="relative",
                        help="false-colour error images: relative squared error or FLIP (default relative)")
    parser.add_argument("--no-warmup", action="store_true",
                        help="time each render cold, shader compilation included (halves the renders)")
    add_gl_options(parser)
    parser.add_argument("--quiet", action="store_true",
                        help="no progress (a bar and a line per render on a terminal, else a final line)")


def cmd_compare(args: argparse.Namespace) -> int:
    """Run `fsgl compare`; every check (samplers, maps, output folder) precedes rendering."""
    check_extras()
    samplers = parse_sampler_list(args.samplers) if args.samplers is not None else default_samplers()
    env_paths = check_environments(args.env or DEFAULT_ENVIRONMENTS)
    out_dir = create_folder(args.out_dir)
    # --env here lists the maps of the rows: the scene takes the first, as render takes its --env.
    scene = load_scene_argument(args, env_paths[0] if args.env else None)
    renders = len(env_paths) * len(samplers) * (1 + len(args.convergence or ())) + len(env_paths)  # + references
    ctx = create_headless_context(args.gl, args.device)  # one context for the comparison and the convergence runs
    try:
        with Progress("compare", "render", renders, quiet=args.quiet) as progress:
            common = dict(grid=args.grid, reference_spp=args.reference_spp, seed=args.seed,
                          warmup=not args.no_warmup, progress=progress.advance, visibility=args.visibility,
                          aa=args.aa)
            result = compare(scene, samplers, env_paths, args.spp, ctx=ctx, **common)
            curves = (convergence(scene, samplers, env_paths, args.convergence, ctx=ctx,
                                  references=result.references(), **common)
                      if args.convergence else None)
    finally:
        ctx.release()
    outputs = [out_dir / "compare.png", out_dir / "compare.json"]
    write_figure(result, outputs[0], args.exposure, args.error_map)
    write_json(result, outputs[1])
    if curves is not None:
        outputs += [out_dir / "convergence.png", out_dir / "convergence.json"]
        plot_convergence(curves, outputs[2])
        write_json(curves, outputs[3])
    print(format_table(result))
    for path in outputs:
        print(f"wrote {path}")
    return 0
