"""Textured glTF models against Blender's Cycles, pixel by pixel: what issue 30 measured
(black texels at seams, unintegrated interiors), each renderer converged.

The model alone (no ground), framed as `fsgl render MODEL` frames it, under a constant
white sky (written as a small EXR that both renderers read), at --size. fsgl: `reference`
(every pixel's box) and its default render (`fs-product`, M = 32, aa 4); Cycles: direct
light, box filter, --spp (tools/cycles_render.py). Printed per model: the relative MSE and
mean ratio of both fsgl renders against Cycles over the covered pixels (those every
renderer sees the model in), and the dark pixels -- fsgl below 0.05 where Cycles is above
0.3 (a black texel, or a dark point where the pixel is bright). OUT/MODEL.png shows
fsgl reference | Cycles | fsgl default.

    python tools/check_cycles_textures.py --blender-python bpy-venv/bin/python \\
        path/to/Duck.glb path/to/DamagedHelmet.glb [--spp 1024] [--size 160x120]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fsgl.arguments import parse_grid
from fsgl.image_io import write_image
from fsgl.metrics import mean_ratio, relative_mse
from fsgl.model import scene_from_model
from fsgl.renderer import Renderer
from fsgl.scene import Environment

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_cycles import (CyclesJob, check_blender_python, fail, output_folder, run_cycles,  # noqa: E402
                          write_side_by_side)

DARK, BRIGHT = 0.05, 0.3  # a dark pixel: fsgl below DARK (luminance-free: its mean) where Cycles is above BRIGHT


def white_sky(folder: Path) -> Path:
    path = folder / "white.exr"
    write_image(path, np.ones((16, 32, 3), np.float32))
    return path


def check(model: Path, args: argparse.Namespace, folder: Path) -> None:
    sky = white_sky(folder)
    width, height = args.size
    scene = scene_from_model(model, ground=False, width=width, height=height, environment=Environment(path=sky))
    renderer = Renderer(scene)
    reference = renderer.render("reference", args.spp)   # pixel_filter box: every pixel's integral
    default = renderer.render("fs-product", 32)
    covered = renderer.aovs(["coverage"], jitters=[(x, y) for x in (-0.4, 0.0, 0.4) for y in (-0.4, 0.0, 0.4)])
    renderer.release()
    job = CyclesJob(scene, [scene.camera], sky, folder / f"cycles-{model.stem}", model, ground=False)
    job.add(0, args.spp, 1, model.stem)
    _, images = run_cycles(args.blender_python, job)
    theirs = images[model.stem]
    inside = covered["coverage"] > 0.999  # the model covers the whole pixel
    write_side_by_side(folder / f"{model.stem}.png", [reference, theirs, default])
    print(f"{model.name} {width}x{height}, white sky, {int(inside.sum())} covered pixels, {args.spp} spp each:")
    for name, ours in (("reference (box)", reference), ("fs-product M=32, aa 4", default)):
        dark = inside & (ours.mean(axis=-1) < DARK) & (theirs.mean(axis=-1) > BRIGHT)
        print(f"  {name:<22} relMSE {relative_mse(ours, theirs, inside):.2e}   mean ratio "
              f"{mean_ratio(ours, theirs, inside):.4f}   dark pixels {int(dark.sum())}")
    print(f"  images: {folder / f'{model.stem}.png'} (fsgl reference | Cycles | fsgl default)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="+", type=Path, help="glTF models (.glb, .gltf)")
    parser.add_argument("--blender-python", required=True, help="a Python that imports bpy (Blender 4.2+)")
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument("--size", type=parse_grid, default=(160, 120))
    parser.add_argument("--out", type=Path, default=None, help="a folder for the images (default: a temporary one)")
    args = parser.parse_args()
    check_blender_python(args.blender_python)
    folder = output_folder(args.out, "fsgl-textures-")
    for model in args.models:
        if not model.is_file():
            fail(f"no model {model}")
        check(model, args, folder)


if __name__ == "__main__":
    main()
