"""fsgl's `reference` against Mitsuba 3 (scalar_rgb, `direct`) on interior pixels.

    python tools/compare_mitsuba.py [--width 128 --height 96 --spp 1024] [--env a.exr ...]

Prints relative MSE and the mean ratio fsgl / Mitsuba per environment map, the render
times, and writes side-by-side PNGs under --out (default out/mitsuba/).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from fsgl.image_io import write_image  # noqa: E402
from fsgl.metrics import interior_mask, mean_ratio, relative_mse  # noqa: E402
from fsgl.renderer import Renderer  # noqa: E402
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE  # noqa: E402
from fsgl.scene import Scene, load_scene  # noqa: E402
from mitsuba_reference import render_mitsuba  # noqa: E402


def compare(scene: Scene, spp: int, mitsuba_spp: int) -> dict[str, float | np.ndarray]:
    start = time.perf_counter()
    renderer = Renderer(scene)
    gbuffer = renderer.gbuffer()
    normal = gbuffer.read("normal")
    mask = interior_mask(gbuffer.read("position")[..., 3] > 0, normal[..., 3], normal[..., :3])
    ours = renderer.render("reference", spp=spp, pixel_filter="box")
    fsgl_seconds = time.perf_counter() - start
    renderer.release()
    start = time.perf_counter()
    theirs = render_mitsuba(scene, mitsuba_spp)
    mitsuba_seconds = time.perf_counter() - start
    return {"relmse": relative_mse(ours, theirs, mask), "ratio": mean_ratio(ours, theirs, mask),
            "pixels": int(mask.sum()), "fsgl_s": fsgl_seconds, "mitsuba_s": mitsuba_seconds,
            "ours": ours, "theirs": theirs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--env", type=Path, nargs="*",
                        default=[ASSETS_DIR / "env" / "clear_sky.exr", ASSETS_DIR / "env" / "overcast.exr"])
    parser.add_argument("--width", type=int, default=128)
    parser.add_argument("--height", type=int, default=96)
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument("--mitsuba-spp", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("out/mitsuba"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    base = load_scene(args.scene)
    print(f"{'map':<16} {'relMSE':>10} {'mean ratio':>11} {'pixels':>7} {'fsgl s':>7} {'mitsuba s':>9}")
    for env_path in args.env:
        scene = base.with_overrides(width=args.width, height=args.height,
                                    environment=replace(base.environment, path=env_path))
        r = compare(scene, args.spp, args.mitsuba_spp or args.spp)
        print(f"{env_path.stem:<16} {r['relmse']:>10.2e} {r['ratio']:>11.4f} {r['pixels']:>7} "
              f"{r['fsgl_s']:>7.1f} {r['mitsuba_s']:>9.1f}")
        write_image(args.out / f"{env_path.stem}.png", np.concatenate([r["ours"], r["theirs"]], axis=1), -1.0)


if __name__ == "__main__":
    main()
