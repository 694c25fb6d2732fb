"""The cost of textures, as ratios measured in one run.

    python tools/bench_textures.py [--size 512x384] [--sampler fs-product] [--spp 32]
                                   [--texture-size 2048] [--repeats 3]

Renders the default scene (assets/scenes/default.toml) three ways, round-robin after an
untimed warm-up, median of --repeats each:

- untextured: the scene as it is (diffuse objects);
- pbr: every object a `pbr` material without textures (the glossy BSDF's cost);
- textured: every object `pbr` with a full --texture-size² set (base colour, metallic-
  roughness, normal and emissive maps of noise), on texture coordinates made here (a box
  projection: the meshes have none).

Issue 21's budget: textured / untextured at most 1.5 at 2048². The machine may be shared:
compare ratios of one run.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from fsgl.arguments import parse_grid
from fsgl.materials import Pbr, Texture
from fsgl.mesh import Mesh
from fsgl.model import load_scene
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import Scene


def box_uvs(mesh: Mesh) -> np.ndarray:
    """(V, 2) texture coordinates by projection along each vertex normal's largest axis."""
    v = mesh.vertices.astype(np.float64)
    axis = np.abs(mesh.normals).argmax(axis=1)
    keep = np.array([[1, 2], [0, 2], [0, 1]])[axis]
    return np.take_along_axis(v, keep, axis=1).astype(np.float32)


def noise_texture(size: int, channels: int, seed: int) -> Texture:
    return Texture(np.random.default_rng(seed).integers(0, 256, (size, size, channels), dtype=np.uint8))


def textured(scene: Scene, size: int) -> Scene:
    normal_map = np.full((size, size, 3), (128, 128, 255), np.uint8)
    normal_map[..., :2] = np.random.default_rng(3).integers(96, 160, (size, size, 2), dtype=np.uint8)
    material = Pbr(base_color=(0.8, 0.8, 0.8), metallic=1.0, roughness=0.6, emissive=(0.01, 0.01, 0.01),
                   base_color_texture=noise_texture(size, 3, 0), metallic_roughness_texture=noise_texture(size, 3, 1),
                   normal_texture=Texture(normal_map), emissive_texture=noise_texture(size, 3, 2))
    objects = []
    for obj in scene.objects:
        mesh = Mesh.create(obj.mesh.vertices, obj.mesh.faces, obj.mesh.normals, obj.name, uvs=box_uvs(obj.mesh))
        objects.append(replace(obj, mesh=mesh, material=material, source=None))
    return replace(scene, objects=tuple(objects))


def untextured_pbr(scene: Scene) -> Scene:
    material = Pbr(base_color=(0.8, 0.8, 0.8), metallic=1.0, roughness=0.6)
    return replace(scene, objects=tuple(replace(obj, material=material) for obj in scene.objects))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="512x384", type=parse_grid, metavar="WxH")
    parser.add_argument("--sampler", default="fs-product")
    parser.add_argument("--spp", default=32, type=int)
    parser.add_argument("--texture-size", default=2048, type=int)
    parser.add_argument("--repeats", default=3, type=int)
    args = parser.parse_args()
    base = load_scene(DEFAULT_SCENE).with_overrides(width=args.size[0], height=args.size[1])
    scenes = {"untextured": base, "pbr": untextured_pbr(base), "textured": textured(base, args.texture_size)}
    renderers = {name: Renderer(scene) for name, scene in scenes.items()}
    times: dict[str, list[float]] = {name: [] for name in scenes}
    for renderer in renderers.values():
        renderer.render(args.sampler, spp=args.spp)  # warm-up: compile, upload
    for _ in range(args.repeats):
        for name, renderer in renderers.items():
            start = time.perf_counter()
            renderer.render(args.sampler, spp=args.spp)
            renderer.ctx.finish()
            times[name].append(time.perf_counter() - start)
    base_time = statistics.median(times["untextured"])
    print(f"{args.sampler}, M={args.spp}, {args.size[0]}x{args.size[1]}, textures {args.texture_size}², "
          f"median of {args.repeats}")
    for name in scenes:
        median = statistics.median(times[name])
        print(f"  {name:10s} {median:7.2f} s   {median / base_time:5.2f}x untextured")


if __name__ == "__main__":
    main()
