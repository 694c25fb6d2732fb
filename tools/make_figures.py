"""Regenerate every figure the docs show, into docs/figures/.

    python tools/make_figures.py                 # everything: hours on llvmpipe (2 cores)
    python tools/make_figures.py --only crop     # one step (repeatable): compare, glossy, scale, crop
    python tools/make_figures.py --dry-run       # print the commands, run nothing

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout;
the renders need fsgl's `compare` extra.) The steps and the figures they write:

- compare: ``fsgl compare --width 256 --height 192 --convergence 8,32,128`` (every
  registered sampler against `reference` at M = 4096, the overcast and clear-sky maps)
  -> compare_default_m32.png (the paper's Figure 1 layout), compare_default_m32.json
  (its numbers) and convergence_default.png (error against M). Shown on the samplers page.
- glossy: ``fsgl compare assets/scenes/glossy.toml --samplers brdf,env,mis,fs-mis,fs-product``
  at the same size and M (the glossy row: conductors and pbr) -> compare_glossy_m32.png,
  compare_glossy_m32.json and convergence_glossy.png. Shown on the samplers page.
- scale: ``python tools/bench_scale.py --plot docs/figures/scale.png`` -> scale.png
  (render time against image size, M, grid and triangles). Shown on the benchmarks page.
- crop: no rendering; from compare_default_m32.png and compare_glossy_m32.png with their
  JSON, the reference, `mis` and the default sampler (fsgl.defaults.DEFAULT_SAMPLER;
  `fs-mis` if a figure predates `fs-product`) side by side with their error images and the
  colour bars, the diffuse scene's rows above the glossy scene's -> figure1_crop.png, the
  picture of the README and the docs' home page.

The crop finds the panels from the figure itself (columns of background between them),
so it follows the samplers the JSON lists, whatever their number.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
COMPARE_ARGS = ["--width", "256", "--height", "192", "--convergence", "8,32,128"]
GLOSSY_ARGS = ["assets/scenes/glossy.toml", "--samplers", "brdf,env,mis,fs-mis,fs-product"]
STEPS = ("compare", "glossy", "scale", "crop")


def run(command: list[str], dry_run: bool) -> None:
    print("+", " ".join(command), flush=True)
    if not dry_run:
        subprocess.run(command, check=True, cwd=ROOT)


def compare_into(scene_args: list[str], name: str, dry_run: bool) -> None:
    """`fsgl compare` of ``scene_args``; its figure, numbers and convergence plot kept as
    compare_<name>_m32.png/.json and convergence_<name>.png."""
    with tempfile.TemporaryDirectory() as tmp:
        run([sys.executable, "-m", "fsgl", "compare", *scene_args, *COMPARE_ARGS, "--out-dir", tmp], dry_run)
        for made, kept in (("compare.png", f"compare_{name}_m32.png"), ("compare.json", f"compare_{name}_m32.json"),
                           ("convergence.png", f"convergence_{name}.png")):
            print(f"  {made} -> docs/figures/{kept}")
            if not dry_run:
                shutil.copyfile(Path(tmp) / made, FIGURES / kept)


def make_compare(dry_run: bool) -> None:
    compare_into([], "default", dry_run)


def make_glossy(dry_run: bool) -> None:
    compare_into(GLOSSY_ARGS, "glossy", dry_run)


def make_scale(dry_run: bool) -> None:
    run([sys.executable, "tools/bench_scale.py", "--plot", "docs/figures/scale.png"], dry_run)


def panel_spans(occupied: list[bool]) -> list[tuple[int, int]]:
    """Runs of occupied columns (or rows): [(start, end)], end exclusive."""
    spans, start = [], None
    for x, full in enumerate(occupied + [False]):
        if full and start is None:
            start = x
        elif not full and start is not None:
            spans.append((start, x))
            start = None
    return spans


def crop_figure1(figures: list[tuple[Path, Path]], out: Path) -> None:
    """Figure 1 of the README: each (figure, its JSON) of `fsgl compare` cropped to the
    reference, `mis` and the default sampler (crop_columns), stacked top to bottom into ``out``."""
    from PIL import Image

    crops = [crop_columns(figure, results) for figure, results in figures]
    gap = 16
    stacked = Image.new("RGB", (max(c.width for c in crops), sum(c.height for c in crops) + gap * (len(crops) - 1)),
                        "white")
    y = 0
    for crop in crops:
        stacked.paste(crop, (0, y))
        y += crop.height + gap
    stacked.save(out, optimize=True)
    print(f"  -> {out.relative_to(ROOT)}")


def crop_columns(figure: Path, results: Path) -> "Image.Image":
    """The reference, `mis` and the default sampler's columns of `fsgl compare`'s figure,
    side by side with the row labels and the colour bars."""
    import numpy as np
    from PIL import Image

    from fsgl.defaults import DEFAULT_SAMPLER

    samplers = json.loads(results.read_text())["settings"]["samplers"]
    best = DEFAULT_SAMPLER if DEFAULT_SAMPLER in samplers else "fs-mis"
    shown = [name for name in ("mis", best) if name in samplers]
    image = Image.open(figure).convert("RGB")
    gray = np.asarray(image.convert("L"))
    # Skip the title (the leading runs of text rows that are centred: they start right of
    # the first fifth, where the panels' labels start at the left), then split the width
    # into panels: runs of columns holding anything darker than the white background, at
    # least 100 pixels wide.
    rows = panel_spans(list((gray < 250).any(axis=1)))
    first_label = next((k for k, (a, b) in enumerate(rows)
                        if (gray[a:b] < 250).any(axis=0).argmax() < gray.shape[1] // 5), 0)
    top = max(0, rows[first_label][0] - 4)
    body = gray[top:]
    spans = [s for s in panel_spans(list((body < 250).any(axis=0))) if s[1] - s[0] >= 100]
    if len(spans) != len(samplers) + 1:
        raise SystemExit(f"{figure}: found {len(spans)} panel columns, expected {len(samplers) + 1} "
                         "(the reference and each sampler of the JSON)")
    right = image.width  # the colour bars right of the last column
    columns = [(0, spans[0][1] + 4)]  # the row labels (map names) and the reference
    for name in shown:
        index = samplers.index(name) + 1
        end = right if index == len(samplers) else spans[index][1] + 4
        columns.append((spans[index][0] - 4, end))
    columns[-1] = (columns[-1][0], right)  # the last column shown keeps the colour bars
    gap = 12
    width = sum(b - a for a, b in columns) + gap * (len(columns) - 1)
    crop = Image.new("RGB", (width, image.height - top), "white")
    x = 0
    for a, b in columns:
        crop.paste(image.crop((a, top, b, image.height)), (x, 0))
        x += b - a + gap
    print(f"  {figure.name}: reference, {', '.join(shown)}")
    return crop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", action="append", choices=STEPS, help="run this step only (repeatable)")
    parser.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    args = parser.parse_args()
    steps = args.only or list(STEPS)
    if "compare" in steps:
        make_compare(args.dry_run)
    if "glossy" in steps:
        make_glossy(args.dry_run)
    if "scale" in steps:
        make_scale(args.dry_run)
    if "crop" in steps:
        print("+ crop docs/figures/compare_{default,glossy}_m32.png -> docs/figures/figure1_crop.png")
        if not args.dry_run:
            crop_figure1([(FIGURES / f"compare_{name}_m32.png", FIGURES / f"compare_{name}_m32.json")
                          for name in ("default", "glossy")], FIGURES / "figure1_crop.png")


if __name__ == "__main__":
    main()
