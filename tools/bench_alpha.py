"""What cut-out surfaces cost (glTF alpha, fsgl.materials.Pbr alpha_mode), as ratios of one run.

The default scene (assets/scenes/default.toml) with its box a textured `pbr` whose alpha is a
4 x 4 checker of holes (texture coordinates from its x and z), about 10% of the scene's
triangles, as:

- "opaque": alpha ignored (the scene compiles no coverage test, as before alpha existed);
- "mask, no holes": "mask" with alpha 1 throughout, the same image as "opaque": the cost of
  the coverage tests alone (the G-buffer's, and the exact shadow rays' at each box hit);
- "mask": the checker's holes, through which the camera and the shadow rays go on;
- "blend": a = 0.5 where the checker is not a hole.

The renders are timed round-robin, --repeats each after an untimed one that compiles the
shaders; medians and the ratio to "opaque" are printed. --aa 1 by default: the holes' edges
make anti-aliased edge pixels (--aa 4 shows them), a cost of the image, not of the test.

    python tools/bench_alpha.py [--size 512x384] [--sampler fs-product] [--spp 32] [--aa 1] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from fsgl.materials import Pbr, Texture
from fsgl.mesh import Mesh
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Scene, load_scene

CHECKER_CELLS = 4


def checker_alpha(side: int = 64, alpha: int = 255) -> Texture:
    """RGBA8, every other of CHECKER_CELLS x CHECKER_CELLS cells a hole (alpha 0)."""
    pixels = np.full((side, side, 4), 200, np.uint8)
    cells = (np.arange(side) * CHECKER_CELLS // side)
    pixels[..., 3] = np.where((cells[:, None] + cells[None, :]) % 2 == 0, alpha, 0)
    return Texture(pixels)


MODES = {"opaque": ("opaque", 255), "mask, no holes": ("mask", None), "mask": ("mask", 255), "blend": ("blend", 128)}


def scene_with_box(mode: str, size: tuple[int, int]) -> tuple[Scene, float]:
    """The default scene, its box cut out as MODES[mode] says (alpha mode, the alpha of the
    checker's other cells; None: no holes), and the box's share of the triangles."""
    scene = load_scene(DEFAULT_SCENE).with_overrides(width=size[0], height=size[1])
    index = next(k for k, obj in enumerate(scene.objects) if obj.name == "box")
    box = scene.objects[index]
    mesh = box.mesh
    lo, hi = mesh.bounds
    uvs = (mesh.vertices[:, [0, 2]] - lo[[0, 2]]) / np.maximum(hi[[0, 2]] - lo[[0, 2]], 1e-9)
    mesh = Mesh.create(mesh.vertices, mesh.faces, mesh.normals, source="box with uvs", uvs=uvs)
    alpha_mode, alpha = MODES[mode]
    texture = checker_alpha(alpha=alpha) if alpha is not None else Texture(np.full((64, 64, 4), 255, np.uint8))
    material = Pbr(base_color=(0.3, 0.5, 0.7), roughness=0.6, alpha_mode=alpha_mode, base_color_texture=texture)
    objects = list(scene.objects)
    objects[index] = replace(box, mesh=mesh, material=material)
    share = len(mesh.faces) / sum(len(obj.mesh.faces) for obj in objects)
    return replace(scene, objects=tuple(objects)), share


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="512x384")
    parser.add_argument("--sampler", default="fs-product")
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--aa", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.lower().split("x"))
    renderers, share = {}, 0.0
    for mode in MODES:
        scene, share = scene_with_box(mode, size)  # type: ignore[arg-type]
        renderers[mode] = Renderer(scene)
        renderers[mode].render(args.sampler, args.spp, aa=args.aa)  # compiles
    times: dict[str, list[float]] = {mode: [] for mode in renderers}
    for _ in range(args.repeats):
        for mode, renderer in renderers.items():
            start = time.perf_counter()
            renderer.render(args.sampler, args.spp, aa=args.aa)
            times[mode].append(time.perf_counter() - start)
    print(f"default scene {size[0]}x{size[1]}, {args.sampler} M = {args.spp}, aa {args.aa}, the box cut out "
          f"({share:.1%} of the triangles), median of {args.repeats}:")
    base = statistics.median(times["opaque"])
    for mode, samples in times.items():
        median = statistics.median(samples)
        print(f"  {mode:<15} {median:7.3f} s   {median / base:5.2f}x opaque")
    for renderer in renderers.values():
        renderer.release()


if __name__ == "__main__":
    main()
