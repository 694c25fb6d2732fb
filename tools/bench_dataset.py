"""What a data set costs: per model (load, BVH, texture upload) and per view, for 1, 4, ...
batch workers, in one run.

A 24-view orbit of ``--model`` at ``--size`` squared under ``--env`` (default: the model's
own default sky), the default sampler, masks on, through `fsgl batch`'s run_batch (worker
start-up, GL contexts, shader compilation and each worker's BVH included: "s/view" is the
whole run over the views). The per-model costs are measured here, once each, on a
headless context: reading the file (meshes and decoded textures), building the BVH and
uploading it, uploading the textures (RGBA8 with mipmaps), and a whole Renderer (all of
these plus the environment's tables and the programs).

    python tools/bench_dataset.py --model path/to/DamagedHelmet.glb [--env MAP.exr]
                                  [--views 24] [--size 512] [--workers 1,4]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from fsgl.batch import run_batch
from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl import create_headless_context
from fsgl.model import load_scene
from fsgl.passes.gbuffer_materials import MaterialDraws
from fsgl.renderer import Renderer
from fsgl.visibility.bvh import build_bvh


def seconds(action) -> tuple[float, object]:
    start = time.perf_counter()
    result = action()
    return time.perf_counter() - start, result


def model_costs(model: Path) -> dict[str, float]:
    """Seconds to load ``model``, build and upload its BVH, upload its textures, build a Renderer."""
    ctx = create_headless_context()
    try:
        load, scene = seconds(lambda: load_scene(model))
        geometry = SceneGeometry.from_scene(scene)
        build, bvh = seconds(lambda: build_bvh(geometry.triangles))
        upload, textures = seconds(lambda: bvh.upload(ctx))
        textures.release()
        draws = MaterialDraws(ctx, geometry.materials)
        texture_upload, _ = seconds(draws.upload_all)
        draws.release()
        renderer_build, renderer = seconds(lambda: Renderer(scene, ctx))
        renderer.release()
        return {"triangles": len(geometry.mesh.faces), "load": load, "bvh build": build, "bvh upload": upload,
                "texture upload": texture_upload, "Renderer": renderer_build}
    finally:
        ctx.release()


def dataset_spec(model: Path, env: Path | None, views: int, size: int) -> dict:
    table = {"scene": str(model), "width": size, "height": size,
             "cameras": [{"kind": "orbit", "count": views, "elevation_deg": 20}]}
    if env is not None:
        table["lighting"] = {"envs": [str(env)]}
    return {"dataset": table}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, required=True)
    parser.add_argument("--env", type=Path, default=None)
    parser.add_argument("--views", type=int, default=24)
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--workers", default="1,4", help="comma-separated worker counts")
    args = parser.parse_args()
    try:
        costs = model_costs(args.model)
        print(f"{args.model.name}: {costs.pop('triangles')} triangles; "
              + ", ".join(f"{name} {value:.3f} s" for name, value in costs.items()))
        spec = dataset_spec(args.model, args.env, args.views, args.size)
        for workers in (int(w) for w in args.workers.split(",")):
            with tempfile.TemporaryDirectory(prefix="fsgl-bench-dataset-") as folder:
                wall, summary = seconds(lambda: run_batch(spec, folder, workers=workers))
            print(f"{args.views} views at {args.size}x{args.size}, {workers} worker{'s' if workers > 1 else ''}: "
                  f"{wall / args.views:.3f} s/view ({wall:.1f} s in all, {summary.rendered} rendered)")
    except FsglError as exc:
        sys.exit(f"bench_dataset: {exc}")


if __name__ == "__main__":
    main()
