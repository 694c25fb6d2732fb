"""Memory and time of a big mesh through fsgl: load, scene geometry, BVH build, upload.

    python tools/bench_big_mesh.py                      # 5M triangles
    python tools/bench_big_mesh.py --triangles 2000000 --png big.png

(fsgl must be importable: installed by tools/setup.sh, or PYTHONPATH=. from the checkout.)

The mesh is a procedural height field (a smooth wavy grid), written as binary PLY into a
temporary folder and read back through ``fsgl.mesh.load_mesh`` as a scene file would.
Each stage prints its wall time and the process's resident memory after it and at its
peak (VmRSS / VmHWM of /proc/self/status; Linux only). The BVH goes into two buffer
textures (their sizes in texels are printed); beyond the driver's GL_MAX_TEXTURE_BUFFER_SIZE
texels (llvmpipe: 2^27, 44M triangles) uploading fails with fsgl's one-line error, and the
Renderer refuses the scene before building the BVH (it stops at 8.4M triangles first, for
the G-buffer's face normals in one storage block); the script reports both as the result
of their stage. Then a Renderer renders 64x48 with brdf, M = 4 (--png: the image,
exposure 0).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Callable, TypeVar

import numpy as np
import trimesh

from fsgl.errors import FsglError
from fsgl.image_io import write_image

T = TypeVar("T")


def height_field(triangles: int) -> trimesh.Trimesh:
    """A wavy n×n grid of about ``triangles`` triangles (two per quad)."""
    n = max(2, int(np.sqrt(triangles / 2)) + 1)
    x, z = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    y = 0.05 * np.sin(9 * x) * np.cos(7 * z)
    vertices = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    index = np.arange(n * n).reshape(n, n)
    a, b, c, d = index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]
    faces = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])
    return trimesh.Trimesh(vertices, faces, process=False)


def memory_mib() -> tuple[float, float]:
    """(current, peak) resident memory of this process in MiB."""
    values = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        key, _, rest = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            values[key] = int(rest.split()[0]) / 1024
    return values.get("VmRSS", float("nan")), values.get("VmHWM", float("nan"))


def stage(name: str, work: Callable[[], T]) -> T | None:
    start = time.perf_counter()
    try:
        result: T | None = work()
        outcome = "ok"
    except FsglError as exc:
        result, outcome = None, f"FsglError: {exc}"
    seconds = time.perf_counter() - start
    rss, peak = memory_mib()
    print(f"{name:<22} {seconds:7.2f} s   rss {rss:7.0f} MiB   peak {peak:7.0f} MiB   {outcome}", flush=True)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--triangles", type=int, default=5_000_000)
    parser.add_argument("--png", type=Path, help="write the rendered image here")
    args = parser.parse_args()

    from fsgl.geometry import SceneGeometry
    from fsgl.gl import buffer_textures, create_headless_context
    from fsgl.mesh import load_mesh
    from fsgl.scene import Environment, Scene, SceneObject, framing_camera
    from fsgl.visibility.bvh import build_bvh

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "big.ply"
        mesh = height_field(args.triangles)
        print(f"{len(mesh.faces)} triangles, {len(mesh.vertices)} vertices")
        mesh.export(path)
        del mesh
        print(f"binary PLY: {path.stat().st_size / 2**20:.0f} MiB")
        stage("start", lambda: None)
        loaded = stage("load_mesh", lambda: load_mesh(path))
        assert loaded is not None
        scene = Scene(framing_camera(loaded.bounds.astype(np.float64), 64, 48),
                      Environment(constant=(1.0, 1.0, 1.0)), (SceneObject(loaded, albedo=(0.5, 0.5, 0.5)),))
        geometry = stage("SceneGeometry", lambda: SceneGeometry.from_scene(scene))
        assert geometry is not None
        bvh = stage("build_bvh", lambda: build_bvh(geometry.triangles))
        assert bvh is not None
        print(f"BVH: {bvh.node_count} nodes ({bvh.nodes.nbytes / 2**20:.0f} MiB), "
              f"triangles {bvh.triangles.nbytes / 2**20:.0f} MiB, depth {bvh.depth}")
        ctx = create_headless_context()
        print(f"{ctx.info['GL_RENDERER']}: buffer textures of at most {buffer_textures.max_texels(ctx)} texels")
        textures = stage("BVH upload", lambda: bvh.upload(ctx))
        if textures is not None:
            print(f"BVH textures: nodes {textures.nodes.texels}, triangles {textures.triangles.texels} texels")
            textures.release()
        bvh = geometry = None  # freed before the Renderer stage

        from fsgl.renderer import Renderer

        def render() -> np.ndarray:
            # Refused before the BVH is built where the driver's limits are too small.
            renderer = Renderer(scene, ctx)
            try:
                return renderer.render("brdf", 4)
            finally:
                renderer.release()
        image = stage("Renderer + render", render)
        if image is not None and args.png is not None:
            write_image(args.png, image)
            print(f"image: {args.png}")
        ctx.release()


if __name__ == "__main__":
    main()
