"""Where `fs-product` keeps its own samples on a glossy pixel: the measurement behind
PRODUCT_GLOSSY_MIN_ALPHA and PRODUCT_GLOSSY_MAX_PEAK (fsgl/shared_constants.py).

A row of `pbr` spheres (plastic, metallic 0, and metal, metallic 1) of the given roughness
values on a diffuse ground, under each map; `fs-product` at M = 32 three ways, each against
`reference`: every glossy pixel given `fs-mis`'s estimate with light blocks (the fallback:
the rule turned off by a GGX alpha floor of 2), the rule as shipped, and the product's
samples on every lobe. Printed per sphere: its alpha, the rule's measure (1 - p_d) /
(alpha^2 cos_o^2) seen along the normal (the rule takes the product below
PRODUCT_GLOSSY_MAX_PEAK), and per map the relative MSE of the three, mean of --seeds
seeds: the rule should be the best of the three, or near it, on every sphere.

    python tools/bench_broad_lobes.py [--maps interior,night,clear_sky] [--roughness 0.15,0.3,0.5,0.75,1]
"""

from __future__ import annotations

import argparse
from contextlib import contextmanager
from typing import Any, Iterator

import numpy as np

from fsgl.gl import shaders
from fsgl.materials import Pbr
from fsgl.materials.bsdf import Bsdf
from fsgl.metrics import relative_squared_error
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR
from fsgl.scene import Scene, load_scene


# (alpha floor, peak) for product_rule: fs-mis's estimate on every glossy pixel, the rule
# as shipped, the product's samples on every lobe.
VARIANTS: dict[str, tuple[float | None, float | None]] = {"fs-mis": (2.0, None), "rule": (None, None),
                                                          "product": (0.0, 1e30)}


BASE_COLOR = (0.9, 0.6, 0.3)  # every sphere's


def spheres_scene(map_name: str, roughness: list[float], size: tuple[int, int]) -> Scene:
    """Plastic spheres in the back row, metal in the front, on a grey diffuse ground."""
    objects: list[dict[str, Any]] = [{"name": "ground", "mesh": str(ASSETS_DIR / "meshes" / "ground.ply"),
                                      "scale": 6.0, "material": "diffuse", "albedo": [0.6, 0.6, 0.6]}]
    spread = 3.2 / max(1, len(roughness) - 1)
    for row, metallic in enumerate((0.0, 1.0)):
        for k, r in enumerate(roughness):
            objects.append({"name": f"{'metal' if metallic else 'plastic'} {r:g}",
                            "mesh": str(ASSETS_DIR / "meshes" / "sphere.ply"),
                            "translate": [-1.6 + k * spread, 0.32, -0.5 + row], "scale": 0.3,
                            "material": "pbr", "base_color": list(BASE_COLOR), "metallic": metallic, "roughness": r})
    return load_scene({"camera": {"eye": [0.0, 2.2, 4.2], "target": [0.0, 0.3, 0.0], "up": [0.0, 1.0, 0.0],
                                  "fov_y": 38.0, "width": size[0], "height": size[1]},
                       "environment": {"path": str(ASSETS_DIR / "env" / f"{map_name}.exr")},
                       "object": objects})


@contextmanager
def product_rule(alpha_floor: float | None, peak: float | None) -> Iterator[None]:
    """Programs built inside see these thresholds (None: as shipped): every program's
    #defines come from shaders.TABLE_DEFINES, and its text keys the program cache."""
    saved = dict(shaders.TABLE_DEFINES)
    if alpha_floor is not None:
        shaders.TABLE_DEFINES["PRODUCT_GLOSSY_MIN_ALPHA"] = alpha_floor
    if peak is not None:
        shaders.TABLE_DEFINES["PRODUCT_GLOSSY_MAX_PEAK"] = peak
    try:
        yield
    finally:
        shaders.TABLE_DEFINES.clear()
        shaders.TABLE_DEFINES.update(saved)


def sphere_errors(renderer: Renderer, reference: np.ndarray, objects: np.ndarray, seeds: int) -> np.ndarray:
    """(objects,) mean relative squared error of fs-product at M = 32 over each object's pixels."""
    error = np.mean([relative_squared_error(renderer.render("fs-product", 32, seed=seed, aa=1, pixel_filter="center"),
                                            reference) for seed in range(seeds)], axis=0)
    return np.array([error[objects == k].mean() for k in range(int(objects.max()) + 1)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", default="interior,night,clear_sky", help="maps of assets/env/, comma-separated")
    parser.add_argument("--roughness", default="0.15,0.3,0.42,0.5,0.6,0.75,1", help="sphere roughness values")
    parser.add_argument("--size", default="256x192")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--reference-spp", type=int, default=4096)
    args = parser.parse_args()
    roughness = [float(r) for r in args.roughness.split(",")]
    size = tuple(int(v) for v in args.size.split("x"))
    maps = args.maps.split(",")
    columns: dict[str, list[np.ndarray]] = {}
    names: list[str] = []
    for map_name in maps:
        scene = spheres_scene(map_name, roughness, size)
        names = [o.name for o in scene.objects]
        renderer = Renderer(scene)
        reference, aovs = renderer.render_with_aovs(["object"], "reference", args.reference_spp, aa=1,
                                                    pixel_filter="center")
        renderer.release()
        errors = []
        for alpha_floor, peak in VARIANTS.values():
            with product_rule(alpha_floor, peak):
                renderer = Renderer(scene)  # its lighting pass keeps its programs: a new one compiles anew
                errors.append(sphere_errors(renderer, reference, aovs["object"], args.seeds))
                renderer.release()
        columns[map_name] = errors
        print(f"{map_name}: done", flush=True)

    up = np.array([0.0, 1.0, 0.0])
    header = f"{'sphere':12} {'alpha':>6} {'peak':>7}" + "".join(
        f" {m + ' ' + next(iter(VARIANTS)):>18} {'rule':>8} {'product':>8}" for m in maps)
    print(header)
    for k, name in enumerate(names):
        if name == "ground":
            continue
        metallic, r = name.startswith("metal"), float(name.split()[-1])
        bsdf = Bsdf.at(Pbr(base_color=BASE_COLOR, metallic=float(metallic), roughness=r).gpu(), up, up)
        alpha = bsdf.params.alpha
        peak = (1.0 - bsdf.diffuse_probability) / alpha ** 2
        row = f"{name:12} {alpha:6.3f} {peak:7.2f}"
        for m in maps:
            fallback, rule, product = columns[m]
            row += f" {fallback[k]:18.2e} {rule[k]:8.2e} {product[k]:8.2e}"
        print(row)


if __name__ == "__main__":
    main()
