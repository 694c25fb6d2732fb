"""glTF alpha against Blender's Cycles: fsgl's "mask" and "blend" surfaces and their shadows,
each renderer converged (Cycles runs in its own Python, tools/cycles_render.py).

The model, written here as a .glb through trimesh: two upright 1 x 1 cards on fsgl's
ground, one MASK (a 4 x 4 checker of holes in its base colour texture's alpha, cutoff 0.5),
one BLEND (alpha 0.5 throughout), under --env (default assets/env/clear_sky.exr at the default scene's scale 0.3, whose
sun throws their shadows across the ground). fsgl: `reference`, box pixel filter; Cycles:
direct light with --transparent-bounces through alpha, box filter. Printed: the relative
MSE and mean ratio over the interior pixels (of the scene with its cards opaque), and over
each card's pixels and the ground with the shadows;
OUT/alpha.png shows fsgl | Cycles.

    python tools/check_cycles_alpha.py --blender-python bpy-venv/bin/python [--spp 1024] [--size 192]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from fsgl.materials import Pbr
from fsgl.renderer import Renderer

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_cycles import card_check_arguments, card_scene, cycles_card_render, interior, print_regions  # noqa: E402

CHECKER_CELLS = 4


def write_cards(path: Path) -> None:
    """The two cards as a .glb: trimesh writes alphaMode, alphaCutoff and the texture."""
    import trimesh
    from PIL import Image
    from trimesh.visual.material import PBRMaterial

    side = 64
    cells = np.arange(side) * CHECKER_CELLS // side
    pixels = np.full((side, side, 4), 220, np.uint8)
    pixels[..., 1] = 120
    pixels[..., 3] = np.where((cells[:, None] + cells[None, :]) % 2 == 0, 255, 0)
    scene = trimesh.Scene()
    for name, x, material in (
            ("mask", -0.7, PBRMaterial(baseColorTexture=Image.fromarray(pixels, "RGBA"), alphaMode="MASK",
                                       alphaCutoff=0.5, metallicFactor=0.0, roughnessFactor=0.8, doubleSided=True)),
            ("blend", 0.7, PBRMaterial(baseColorFactor=[60, 120, 220, 128], alphaMode="BLEND", metallicFactor=0.0,
                                       roughnessFactor=0.8, doubleSided=True))):
        vertices = np.array([[x - 0.5, 0.0, 0.0], [x + 0.5, 0.0, 0.0], [x + 0.5, 1.0, 0.0], [x - 0.5, 1.0, 0.0]])
        uvs = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])  # trimesh's: v up
        card = trimesh.Trimesh(vertices, [[0, 1, 2], [0, 2, 3]], process=False,
                               visual=trimesh.visual.TextureVisuals(uv=uvs, material=material))
        scene.add_geometry(card, node_name=name, geom_name=name)
    scene.export(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    card_check_arguments(parser)
    parser.add_argument("--transparent-bounces", type=int, default=8)
    args = parser.parse_args()
    folder, model, scene = card_scene(args, "alpha", write_cards)
    renderer = Renderer(scene)
    ours = renderer.render("reference", args.spp, pixel_filter="box")
    renderer.release()
    # Where each card is, from the scene with its cards opaque (a blended card's own
    # G-buffer is a dither of card and ground).
    opaque = replace(scene, objects=tuple(replace(obj, material=replace(obj.material, alpha_mode="opaque"))
                                          if isinstance(obj.material, Pbr) else obj for obj in scene.objects))
    renderer = Renderer(opaque)
    mask = interior(renderer, scene.camera)
    objects = renderer.aovs(["object"])["object"]
    renderer.release()
    theirs = cycles_card_render(args, scene, folder, model, "alpha", ours, transparent_bounces=args.transparent_bounces)
    print(f"alpha cards {args.size}x{int(args.size * 0.75)}, {args.spp} spp each, {args.env.name}:")
    index = {obj.name: k for k, obj in enumerate(scene.objects)}
    regions = {"interior": mask, "mask card": mask & (objects == index["mask"]),
               "blend card": mask & (objects == index["blend"]),
               "ground (and the shadows)": mask & (objects == index["ground"])}
    print_regions(ours, theirs, regions)
    print(f"images: {folder / 'alpha.png'} (fsgl | Cycles)")


if __name__ == "__main__":
    main()
