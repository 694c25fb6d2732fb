"""fsgl's default sampler against Blender's Cycles (direct light only) to the same error.

    python tools/bench_cycles.py --model path/to/DamagedHelmet.glb --env path/to/map.exr \\
        [--views 24] [--size 256] [--error-views 4] [--blender-python bpy-venv/bin/python]
    python tools/bench_cycles.py --model M.glb --env MAP.exr --check-sky   # the map's mapping only

The scene is the model as `fsgl render M.glb` makes it (its ground, framed for --size)
under the map, seen from an orbit of --views cameras 20 degrees up (fsgl.dataset.cameras).
On --error-views of the views, spread over the orbit, each renderer is measured against
its own converged reference: fsgl's default sampler (fsgl.defaults: sampler, M, aa)
against its `reference` sampler at --fsgl-reference-spp, Cycles against itself at
--cycles-reference-spp; each reference is made of two halves with other seeds, whose
difference estimates the reference's own error, which is taken off the measured errors
(Reference). Cycles renders a ladder 1, 2, 4 ... --ladder-spp on those views; the count
at which its error equals fsgl's is interpolated on log-log axes where two rungs bracket
it, and beyond the ladder follows 1/samples from the upper rungs (matched_samples).

Then every view is timed, fsgl and Cycles in turn view by view (Cycles as a server that
keeps its scene), so that both see the same load where other work shares the cores: fsgl
at its defaults (one Renderer, an untimed render first, G-buffer cache off), Cycles at the
matched count, or at --timed-spp if fewer, its time then scaled to the count (its time per
view is linear in the samples: the ladder shows it). The ratio: Cycles seconds per view
over fsgl's, to the same error (> 1: fsgl sooner); wall time, and CPU time (all threads)
as a check.

Cycles runs in Blender's own Python (`pip install bpy` in a Python 3.11 venv), as
tools/cycles_render.py, which says how Cycles is set up; both renderers on all cores of
this machine. The map Cycles gets is the radiance fsgl renders with (its checks applied:
negative texels clamped), written as EXR into --out, with which the renders and the
side-by-side PNGs stay (fsgl reference | Cycles reference | fsgl default | Cycles timed).
--check-sky renders the map alone (no model, no ground) in both, converged, at rotations 0
and 60 degrees, through both of Cycles' lookups (tools/cycles_render.py set_world), and
prints their relative MSE and mean ratio: the mapping, the camera and the rotation agree,
or the numbers above mean nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import tempfile
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, NoReturn, Sequence

import numpy as np

from fsgl.dataset.cameras import Framing, SetTable, orbit
from fsgl.defaults import DEFAULT_AA, DEFAULT_SAMPLER, DEFAULT_SPP
from fsgl.envmap import luminance, read_radiance
from fsgl.errors import FsglError
from fsgl.image_io import read_image, write_image
from fsgl.metrics import interior_mask, mean_ratio, relative_mse
from fsgl.model import DEFAULT_UP, UP_ROTATIONS, load_scene
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR
from fsgl.scene import Camera, Environment, Scene
from fsgl.settings import RenderSettings

CYCLES_RENDER = Path(__file__).resolve().parent / "cycles_render.py"
ANSWER = "cycles_render: "  # the mark of its answers on stdout (tools/cycles_render.py ANSWER)
ELEVATION_DEG = 20.0
SKY_ROTATIONS_DEG = (0.0, 60.0)
SKY_VIEWS = 3
SKY_LOOKUPS = ("texture", "exact")
SKY_SPP = 1024  # fsgl: 16 passes, each at another point of the pixel
REFERENCE_SEEDS = (1000, 1001)  # the two halves of each reference
MATCHED_SEED = 2000
FIT_FROM_SPP = 8  # Cycles' rungs from here up follow 1/samples (lower ones sit above it)


def fail(message: str) -> NoReturn:
    raise SystemExit(f"bench_cycles: {message}")


def threads() -> int:
    return len(os.sched_getaffinity(0))


# -- inputs ---------------------------------------------------------------------------------
def check_inputs(args: argparse.Namespace) -> None:
    """One line for each thing that is missing, before anything renders."""
    if not args.model.is_file():
        fail(f"no model file {args.model}")
    if args.model.suffix.lower() not in (".glb", ".gltf"):
        fail(f"{args.model}: Cycles gets the model through Blender's glTF importer: give a .glb or .gltf")
    if not args.env.is_file():
        fail(f"no environment map {args.env}")
    check_blender_python(args.blender_python)


def check_blender_python(python: str) -> None:
    """One line where ``python`` is not there or cannot import bpy."""
    if not Path(python).is_file():
        fail(f"no Blender Python {python}: python3.11 -m venv bpy-venv && "
             f"bpy-venv/bin/pip install bpy, then --blender-python bpy-venv/bin/python")
    probe = subprocess.run([python, "-c", "import bpy"], capture_output=True, text=True)
    if probe.returncode != 0:
        fail(f"{python} cannot import bpy: pip install bpy into its venv")


def card_check_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of the card checks against Cycles (check_cycles_alpha, _features)."""
    parser.add_argument("--blender-python", required=True, help="a Python that imports bpy (Blender 4.2+)")
    parser.add_argument("--env", type=Path, default=ASSETS_DIR / "env" / "clear_sky.exr")
    parser.add_argument("--env-scale", type=float, default=0.3, help="the default scene's: the sunlit ground below 1")
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument("--size", type=int, default=192)
    parser.add_argument("--out", type=Path, default=None, help="a folder for the images (default: a temporary one)")


def card_scene(args: argparse.Namespace, name: str, write: Callable[[Path], None]) -> tuple[Path, Path, Scene]:
    """A card check's output folder, its model (``write`` makes OUT/cards.glb) and the scene
    of it as `fsgl render` frames it (ground last), size x 3/4 size, under --env at
    --env-scale; first a one-line exit where --blender-python cannot run Blender."""
    check_blender_python(args.blender_python)
    folder = output_folder(args.out, f"fsgl-{name}-")
    model = folder / "cards.glb"
    write(model)
    scene = load_scene(model, width=args.size, height=int(args.size * 0.75))
    return folder, model, scene.with_overrides(environment=Environment(path=args.env, scale=args.env_scale))


def cycles_card_render(args: argparse.Namespace, scene: Scene, folder: Path, model: Path, name: str,
                       ours: np.ndarray, **options: Any) -> np.ndarray:
    """Cycles' render of a card check's scene at --spp (CyclesJob ``options``), written
    beside fsgl's ``ours`` as OUT/NAME.png."""
    job = CyclesJob(scene, [scene.camera], cycles_map(scene.environment, folder), folder / "cycles", model, **options)
    job.add(0, args.spp, 1, name)
    _, images = run_cycles(args.blender_python, job)
    write_side_by_side(folder / f"{name}.png", [ours, images[name]])
    return images[name]


def print_regions(ours: np.ndarray, theirs: np.ndarray, regions: dict[str, np.ndarray]) -> None:
    """One line per non-empty region: relative MSE and mean ratio of fsgl over Cycles."""
    width = max(len(name) for name in regions) + 2
    for name, region in regions.items():
        if region.sum():
            print(f"  {name:<{width}} relMSE {relative_mse(ours, theirs, region):.2e}   mean ratio "
                  f"{mean_ratio(ours, theirs, region):.4f}   ({int(region.sum())} pixels)")


def output_folder(out: Path | None, prefix: str) -> Path:
    """``out`` (made), or a new temporary folder."""
    folder = out or Path(tempfile.mkdtemp(prefix=prefix))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def bench_scene(model: Path, env: Path, size: int) -> Scene:
    """The model as `fsgl render` makes it (ground last), under ``env``."""
    scene = load_scene(model, width=size, height=size)
    return scene.with_overrides(environment=Environment(path=env))


def orbit_cameras(scene: Scene, views: int, size: int) -> list[Camera]:
    framing = Framing.of_model(scene.objects[:-1], size, size)
    return orbit(SetTable({"kind": "orbit", "count": views, "elevation_deg": ELEVATION_DEG}, "bench"), framing)


def error_view_indices(views: int, count: int) -> list[int]:
    """``count`` views spread evenly over the orbit."""
    return sorted({k * views // count for k in range(min(count, views))})


# -- the Cycles side -----------------------------------------------------------------------
def cycles_map(env: Environment, folder: Path) -> Path:
    """The radiance fsgl renders with (negative texels clamped, primaries converted) as an
    EXR, so that both renderers see the same map; scale and rotation stay parameters."""
    path = folder / "environment.exr"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # fsgl's own load of the map has said it already
        write_image(path, read_radiance(env.path))
    return path


def camera_entry(camera: Camera) -> dict[str, Any]:
    return {"eye": list(camera.eye), "target": list(camera.target), "up": list(camera.up),
            "fov_y": camera.fov_y, "width": camera.width, "height": camera.height}


def ground_entry(scene: Scene) -> dict[str, Any]:
    ground = scene.objects[-1]
    mesh = ground.world_mesh()
    return {"vertices": mesh.vertices.tolist(), "faces": mesh.faces.tolist(),
            "albedo": list(ground.bsdf.albedo)}


def placement() -> np.ndarray:
    """fsgl's world from a glTF's own space: load_scene's turn for the default up axis
    (the identity for +Y); model_offset checks that Blender's import lands there."""
    matrix = np.eye(4)
    matrix[:3, :3] = UP_ROTATIONS[DEFAULT_UP]
    return matrix


@dataclass
class CyclesJob:
    """What tools/cycles_render.py renders: one scene, many (camera, samples, seed) renders."""

    scene: Scene
    cameras: list[Camera]
    map_path: Path
    folder: Path
    model: Path | None  # None: the map alone (no model, no ground)
    lookup: str = "texture"  # the map's lookup in Cycles (tools/cycles_render.py set_world)
    renders: list[dict[str, Any]] | None = None
    transparent_bounces: int = 0  # through alpha surfaces (tools/check_cycles_alpha.py)
    ground: bool = True  # the scene's last object is fsgl's ground under the model (False: no ground)

    def add(self, camera: int, samples: int, seed: int, name: str) -> None:
        self.renders = (self.renders or []) + [{"camera": camera, "samples": samples, "seed": seed, "name": name}]

    def entry(self) -> dict[str, Any]:
        env = self.scene.environment
        return {"model": str(self.model) if self.model else None, "model_matrix": placement().tolist(),
                "ground": ground_entry(self.scene) if self.model and self.ground else None,
                "environment": {"path": str(self.map_path), "rotation_deg": env.rotation_deg, "scale": env.scale,
                                "lookup": self.lookup},
                "cameras": [camera_entry(c) for c in self.cameras], "renders": self.renders or [],
                "threads": threads(), "output": str(self.folder), "transparent_bounces": self.transparent_bounces}


def write_job(job: CyclesJob) -> Path:
    job.folder.mkdir(parents=True, exist_ok=True)
    path = job.folder / "job.json"
    path.write_text(json.dumps(job.entry()))
    return path


def run_cycles(python: str, job: CyclesJob) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Blender's result.json and each render's image by name."""
    done = subprocess.run([python, str(CYCLES_RENDER), str(write_job(job))], capture_output=True, text=True)
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["(no output)"]
        fail(f"Cycles failed (exit {done.returncode}): {tail[0]}")
    result = json.loads((job.folder / "result.json").read_text())
    return result, {r["name"]: read_image(Path(r["file"]))[..., :3] for r in result["renders"]}


class CyclesServer:
    """tools/cycles_render.py --serve: the scene set up once, then one render per request,
    so that the caller can take turns with it (both renderers see the same load)."""

    def __init__(self, python: str, job: CyclesJob) -> None:
        path = write_job(job)
        self.log = open(job.folder / "blender.log", "w")
        self.process = subprocess.Popen([python, str(CYCLES_RENDER), "--serve", str(path)], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=self.log, text=True, bufsize=1)

    def render(self, camera: int, samples: int, seed: int, name: str) -> tuple[Timed, np.ndarray]:
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(json.dumps({"camera": camera, "samples": samples, "seed": seed, "name": name}) + "\n")
        self.process.stdin.flush()
        for line in self.process.stdout:
            if line.startswith(ANSWER):
                answer = json.loads(line[len(ANSWER):])
                return Timed(answer["seconds"], answer["cpu_seconds"]), read_image(Path(answer["file"]))[..., :3]
        fail(f"Cycles stopped (exit {self.process.wait()}); see {self.log.name}")

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait()
        self.log.close()


def model_offset(scene: Scene, result: dict[str, Any]) -> float:
    """How far (in model radii) Blender's import of the model lies from fsgl's: fsgl reads
    a glTF's nodes in the file's own +Y-up space, Blender's importer turns it Z-up."""
    vertices = np.concatenate([obj.world_mesh().vertices for obj in scene.objects[:-1]])
    ours = np.array([vertices.min(axis=0), vertices.max(axis=0)], np.float64)
    theirs = np.array(result["model_box"], np.float64)
    return float(np.abs(ours - theirs).max() / max(np.ptp(vertices, axis=0).max(), 1e-12))


# -- references and errors -----------------------------------------------------------------
@dataclass(frozen=True)
class Reference:
    """A converged image and its own estimated relative MSE, from its two halves."""

    image: np.ndarray
    error: float

    @staticmethod
    def of_halves(first: np.ndarray, second: np.ndarray) -> "Reference":
        # relMSE(h1, mean) averages ((h1 - h2)/2)^2 / (mean^2 + eps): for independent halves
        # (h1 - h2)/2 spreads as the mean's own noise does, and the denominator is the one of
        # the errors it is taken off (a firefly in the mean weighs there as much as here).
        mean = (first + second) / 2.0
        return Reference(mean, relative_mse(first, mean))


def error(images: Sequence[np.ndarray], references: Sequence[Reference]) -> float:
    """The mean relative MSE over views, the references' own noise taken off
    (E relMSE(x, r) ~ err(x) + err(r) for independent x and r)."""
    return float(np.mean([relative_mse(x, r.image) - r.error for x, r in zip(images, references)]))


def per_sample_error(ladder: Sequence[int], errors: Sequence[float]) -> float:
    """C in error = C / samples, pooled over the rungs from FIT_FROM_SPP up, each weighted
    by its samples: Cycles' rare fireflies make one rung's error a noisy estimate, and the
    rungs with more samples hold more of them."""
    rungs = [(s, e) for s, e in zip(ladder, errors) if s >= FIT_FROM_SPP]
    return sum(e * s * s for s, e in rungs) / sum(s for s, _ in rungs)


def matched_samples(ladder: Sequence[int], errors: Sequence[float], target: float) -> tuple[float, str]:
    """The sample count at which the error equals ``target``: interpolated linearly on
    log-log axes between the first two rungs that bracket it, else (beyond the ladder)
    along 1/samples from per_sample_error."""
    for (s0, e0), (s1, e1) in zip(zip(ladder, errors), zip(ladder[1:], errors[1:])):
        if e0 >= target >= e1 > 0:
            t = math.log(target / e0) / math.log(e1 / e0)
            return math.exp(math.log(s0) + t * math.log(s1 / s0)), "log-log interpolated"
    return per_sample_error(ladder, errors) / target, f"as 1/samples from rungs >= {FIT_FROM_SPP}"


def power_law_samples(ladder: Sequence[int], errors: Sequence[float], target: float) -> float:
    """The sample count for ``target`` on a power law fitted (least squares, log-log) to the
    rungs from FIT_FROM_SPP up: a second opinion where the ladder ends above the target."""
    rungs = [(s, e) for s, e in zip(ladder, errors) if s >= FIT_FROM_SPP and e > 0]
    slope, intercept = np.polyfit(np.log([s for s, _ in rungs]), np.log([e for _, e in rungs]), 1)
    return float(np.exp((math.log(target) - intercept) / slope))


# -- the fsgl side -------------------------------------------------------------------------
@dataclass(frozen=True)
class Timed:
    """Wall and CPU seconds (all threads of the process: llvmpipe's, Cycles') of a render."""

    wall: float
    cpu: float


def timed_render(render: Callable[[], np.ndarray]) -> tuple[Timed, np.ndarray]:
    wall, cpu = time.perf_counter(), time.process_time()
    image = render()
    return Timed(time.perf_counter() - wall, time.process_time() - cpu), image


def take_turns(renderer: Renderer, server: CyclesServer, cameras: Sequence[Camera],
               samples: int) -> tuple[list[Timed], list[Timed], list[np.ndarray]]:
    """Each view by fsgl's defaults, then by Cycles at ``samples``, in turn, so that both
    see the same load of the machine; fsgl's times, Cycles' times and images."""
    settings = RenderSettings()
    renderer.render(settings, camera=cameras[0])  # untimed: shader compilation
    ours, theirs, images = [], [], []
    for k, camera in enumerate(cameras):
        ours.append(timed_render(lambda: renderer.render(settings, camera=camera))[0])
        timed, image = server.render(k, samples, MATCHED_SEED, f"v{k}")
        theirs.append(timed)
        images.append(image)
    return ours, theirs, images


def fsgl_reference(renderer: Renderer, camera: Camera, spp: int) -> Reference:
    halves = [renderer.render("reference", spp // 2, camera=camera, seed=seed, pixel_filter="center")
              for seed in REFERENCE_SEEDS]
    return Reference.of_halves(*halves)


def interior(renderer: Renderer, camera: Camera) -> np.ndarray:
    """Covered pixels away from silhouettes and creases, where fsgl's pixel centre and
    Cycles' pixel box see the same surface."""
    gbuffer = renderer.gbuffer(camera)
    normal = gbuffer.read("normal")
    return interior_mask(gbuffer.read("position")[..., 3] > 0, normal[..., 3], normal[..., :3])


def median_ratio(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> float:
    """The median over ``mask`` of the pixels' luminance ratio: blind to the few pixels
    where a sharp reflection of a small bright light lands (fsgl shades pixel centres)."""
    ratio = luminance(image[mask]) / np.maximum(luminance(reference[mask]), 1e-12)
    return float(np.median(ratio))


def mean_timed(times: Sequence[Timed], factor: float = 1.0) -> Timed:
    return Timed(factor * float(np.mean([t.wall for t in times])), factor * float(np.mean([t.cpu for t in times])))


# -- the runs ------------------------------------------------------------------------------
def ladder_of(top: int) -> list[int]:
    return [2 ** k for k in range(int(math.log2(top)) + 1)]


def write_side_by_side(path: Path, images: Sequence[np.ndarray]) -> None:
    write_image(path, np.concatenate(list(images), axis=1), 0.0)


def load() -> str:
    return "load %.1f" % os.getloadavg()[0]


@dataclass
class FsglErrors:
    error: float
    references: list[Reference]
    images: list[np.ndarray]  # the error views' default renders
    masks: list[np.ndarray]   # their interior pixels


def fsgl_errors(args: argparse.Namespace, renderer: Renderer, cameras: list[Camera], picked: list[int]) -> FsglErrors:
    """fsgl's defaults and converged reference on the error views (the same settings
    render the same image, bit for bit: the timed renders of these views are these)."""
    images = [renderer.render(RenderSettings(), camera=cameras[k]) for k in picked]
    references = [fsgl_reference(renderer, cameras[k], args.fsgl_reference_spp) for k in picked]
    masks = [interior(renderer, cameras[k]) for k in picked]
    (args.out / "fsgl").mkdir(exist_ok=True)
    for k, image, reference in zip(picked, images, references):
        write_image(args.out / "fsgl" / f"v{k}-ref.exr", reference.image)
        write_image(args.out / "fsgl" / f"v{k}-default.exr", image)
    run = FsglErrors(error(images, references), references, images, masks)
    print(f"fsgl: relMSE {run.error:.3e} (its reference's own {np.mean([r.error for r in references]):.1e}), "
          f"{load()}", flush=True)
    return run


@dataclass
class CyclesLadder:
    ladder: list[int]
    errors: list[float]
    references: list[Reference]


def run_ladder(args: argparse.Namespace, scene: Scene, cameras: list[Camera], picked: list[int],
               map_path: Path) -> CyclesLadder:
    ladder = ladder_of(args.ladder_spp)
    job = CyclesJob(scene, cameras, map_path, args.out / "ladder", args.model)
    for k in picked:
        for seed, rung in enumerate(ladder):
            job.add(k, rung, seed, f"v{k}-s{rung}")
        for seed in REFERENCE_SEEDS:
            job.add(k, args.cycles_reference_spp // 2, seed, f"v{k}-ref{seed}")
    result, images = run_cycles(args.blender_python, job)
    offset = model_offset(scene, result)
    if offset > 1e-4:
        fail(f"Blender placed the model {offset:.2e} of its size away from fsgl's placement")
    references = [Reference.of_halves(*(images[f"v{k}-ref{seed}"] for seed in REFERENCE_SEEDS)) for k in picked]
    errors = [error([images[f"v{k}-s{rung}"] for k in picked], references) for rung in ladder]
    seconds = {r["name"]: Timed(r["seconds"], r["cpu_seconds"]) for r in result["renders"]}
    print(f"Cycles (Blender {result['blender']}, {result['threads']} threads, {result['sampling_pattern']}; the model "
          f"within {offset:.0e} of its size of fsgl's placement), its reference's own relMSE "
          f"{np.mean([r.error for r in references]):.1e}, {load()}; spp: relMSE, s/view")
    for rung, e in zip(ladder, errors):
        print(f"  {rung:>5}: {e:.3e}  {mean_timed([seconds[f'v{k}-s{rung}'] for k in picked]).wall:.3f}")
    return CyclesLadder(ladder, errors, references)


def compare_references(args: argparse.Namespace, picked: list[int], fsgl: FsglErrors, ladder: CyclesLadder,
                       matched: list[np.ndarray]) -> None:
    """Converged fsgl against converged Cycles (their materials differ a little), and the
    side-by-side PNGs: fsgl reference | Cycles reference | fsgl default | Cycles timed."""
    for k, ours, theirs, mask, image in zip(picked, fsgl.references, ladder.references, fsgl.masks, fsgl.images):
        print(f"  view {k}: fsgl reference / Cycles reference: mean ratio {mean_ratio(ours.image, theirs.image):.4f}"
              f" (interior {mean_ratio(ours.image, theirs.image, mask):.4f}, median pixel "
              f"{median_ratio(ours.image, theirs.image, mask):.4f}), relMSE interior "
              f"{relative_mse(ours.image, theirs.image, mask):.2e}")
        write_side_by_side(args.out / f"view{k:02d}.png", (ours.image, theirs.image, image, matched[k]))


def benchmark(args: argparse.Namespace) -> None:
    scene = bench_scene(args.model, args.env, args.size)
    cameras = orbit_cameras(scene, args.views, args.size)
    picked = error_view_indices(args.views, args.error_views)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"{args.model.name} under {args.env.name}, {args.views} views {args.size}x{args.size}, error views "
          f"{picked}, {threads()} threads; fsgl {DEFAULT_SAMPLER} M = {DEFAULT_SPP} aa {DEFAULT_AA} "
          f"(reference {args.fsgl_reference_spp}), Cycles reference {args.cycles_reference_spp}, {load()}", flush=True)
    renderer = Renderer(scene)
    renderer.gbuffer_cache.max_bytes = 0  # time whole renders, G-buffers included (fsgl.gbuffer_cache)
    fsgl = fsgl_errors(args, renderer, cameras, picked)
    map_path = cycles_map(scene.environment, args.out)
    ladder = run_ladder(args, scene, cameras, picked, map_path)

    spp, how = matched_samples(ladder.ladder, ladder.errors, fsgl.error)
    count = max(1, round(spp))
    timed = min(count, args.timed_spp)  # every view at this count; the time scales with the samples
    server = CyclesServer(args.blender_python, CyclesJob(scene, cameras, map_path, args.out / "timed", args.model))
    fsgl_times, cycles_times, images = take_turns(renderer, server, cameras, timed)
    server.close()
    renderer.release()
    at_timed = error([images[k] for k in picked], ladder.references)
    print(f"Cycles at {timed} spp on every view: relMSE {at_timed:.3e} (1/samples from the ladder: "
          f"{per_sample_error(ladder.ladder, ladder.errors) / timed:.3e}), {load()}")
    compare_references(args, picked, fsgl, ladder, images)

    ours, theirs = mean_timed(fsgl_times), mean_timed(cycles_times, count / timed)
    scaled = f", scaled from {timed}" if timed != count else ""
    print(f"\n{'renderer':<40} {'relMSE':>10} {'s/view':>8} {'CPU s/view':>11}")
    print(f"{f'fsgl {DEFAULT_SAMPLER} M={DEFAULT_SPP} aa={DEFAULT_AA}':<40} {fsgl.error:>10.3e} {ours.wall:>8.3f} "
          f"{ours.cpu:>11.3f}")
    print(f"{f'Cycles {spp:.0f} spp{scaled}':<40} {fsgl.error:>10.3e} {theirs.wall:>8.3f} {theirs.cpu:>11.3f}")
    fitted = power_law_samples(ladder.ladder, ladder.errors, fsgl.error)
    print(f"  (fsgl's views {min(t.wall for t in fsgl_times):.3f} to {max(t.wall for t in fsgl_times):.3f} s; "
          f"Cycles matched {how}; a power law fitted to the rungs from {FIT_FROM_SPP} up: {fitted:.0f} spp)")
    print(f"Cycles time / fsgl time to equal error: {theirs.wall / ours.wall:.2f}x (CPU time "
          f"{theirs.cpu / ours.cpu:.2f}x), {load()}", flush=True)


def check_sky(args: argparse.Namespace) -> None:
    """The map alone, converged in both renderers, at each of SKY_ROTATIONS_DEG, through
    each of Cycles' lookups."""
    model_scene = bench_scene(args.model, args.env, args.size)
    cameras = orbit_cameras(model_scene, SKY_VIEWS, args.size)
    cameras.append(Camera((0.0, 0.0, 0.0), (0.3, 1.0, 0.2), (0.0, 0.0, -1.0), cameras[0].fov_y, args.size, args.size))
    args.out.mkdir(parents=True, exist_ok=True)
    map_path = cycles_map(model_scene.environment, args.out)
    print(f"the map alone, fsgl reference (box filter) and Cycles at {SKY_SPP} spp, {len(cameras)} views "
          f"(the last one looking up); relMSE (mean ratio fsgl / Cycles)")
    print(f"{'rotation':>8} {'view':>4} " + " ".join(f"{'Cycles ' + lookup:>24}" for lookup in SKY_LOOKUPS))
    for rotation in SKY_ROTATIONS_DEG:
        scene = Scene(cameras[0], replace(model_scene.environment, rotation_deg=rotation), ())
        renderer = Renderer(scene)
        ours = [renderer.render("reference", SKY_SPP, camera=c, pixel_filter="box") for c in cameras]
        renderer.release()
        theirs = {lookup: sky_cycles(args, scene, cameras, map_path, lookup, rotation) for lookup in SKY_LOOKUPS}
        for k, image in enumerate(ours):
            others = [theirs[lookup][k] for lookup in SKY_LOOKUPS]
            cells = " ".join(f"{relative_mse(image, o):>14.2e} ({mean_ratio(image, o):.4f})" for o in others)
            print(f"{rotation:>8g} {k:>4} {cells}", flush=True)
            write_side_by_side(args.out / f"sky{rotation:g}-view{k}.png", (image, *others))


def sky_cycles(args: argparse.Namespace, scene: Scene, cameras: list[Camera], map_path: Path, lookup: str,
               rotation: float) -> list[np.ndarray]:
    job = CyclesJob(scene, cameras, map_path, args.out / f"sky{rotation:g}-{lookup}", None, lookup)
    for k in range(len(cameras)):
        job.add(k, SKY_SPP, 0, f"v{k}")
    _, images = run_cycles(args.blender_python, job)
    return [images[f"v{k}"] for k in range(len(cameras))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=Path, required=True, help="a textured glTF (.glb or .gltf)")
    parser.add_argument("--env", type=Path, required=True, help="an equirect HDR map (.exr or .hdr)")
    parser.add_argument("--views", type=int, default=24)
    parser.add_argument("--size", type=int, default=256, help="square images of this many pixels a side")
    parser.add_argument("--error-views", type=int, default=4, help="views on which the errors are measured")
    parser.add_argument("--fsgl-reference-spp", type=int, default=1024)
    parser.add_argument("--cycles-reference-spp", type=int, default=512)
    # 128: on the Duck, 1/samples beyond a ladder that ended at 64 said 96 spp where a rung
    # of 128 then interpolated 74 (Cycles' Sobol samples converge faster than 1/samples).
    parser.add_argument("--ladder-spp", type=int, default=128, help="Cycles' highest rung: 1, 2, 4 ... this")
    parser.add_argument("--timed-spp", type=int, default=32,
                        help="Cycles renders every view at the matched count or this many samples if fewer, "
                             "and its time is scaled to the matched count")
    parser.add_argument("--blender-python", default="bpy-venv/bin/python", help="a Python that can import bpy")
    parser.add_argument("--out", type=Path, default=None, help="renders and PNGs (default out/cycles/MODEL-MAP)")
    parser.add_argument("--check-sky", action="store_true", help="only compare the map alone in both renderers")
    args = parser.parse_args()
    check_inputs(args)
    args.out = args.out or Path("out/cycles") / f"{args.model.stem}-{args.env.stem}"
    try:
        (check_sky if args.check_sky else benchmark)(args)
    except FsglError as exc:
        fail(str(exc))


if __name__ == "__main__":
    main()
