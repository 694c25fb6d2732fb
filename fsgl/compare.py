"""`fsgl compare`: samplers against a converged reference at equal M (the paper's Figure 1).

    result = compare(scene, ["brdf", "fs"], [Path("overcast.exr")], spp=32)
    write_figure(result, Path("out/compare.png"))   # renders and false-colour error images
    write_json(result, Path("out/compare.json"))    # metrics, seconds and settings
    print(format_table(result))
    curves = convergence(scene, ["brdf", "fs"], [Path("overcast.exr")], [8, 16, 32, 64],
                         references=result.references())
    plot_convergence(curves, Path("out/convergence.png"))

Every sampler renders the same scene, pixel centres only, at the same M; errors are
measured against `reference` rendered with ``reference_spp`` samples under each map.
One Renderer (geometry, BVH, environment uploaded once) serves all renders of a map.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Iterable, Sequence, TypeVar, cast

import moderngl
import numpy as np

import fsgl
from fsgl.envmap import luminance
from fsgl.errors import FsglError
from fsgl.gl import create_headless_context
from fsgl.atomic import write_atomically
from fsgl.metrics import RELATIVE_MSE_EPSILON, relative_mse, rmse
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.samplers import (DEFAULT_GRID, DEFAULT_SPP, REFERENCE_PASS_SPP, SAMPLERS, check_grid,
                           check_spp, get_sampler)
from fsgl.scene import Scene
from fsgl.visibility import DEFAULT_VISIBILITY, VISIBILITY_MODES, check_visibility

REFERENCE = "reference"
DEFAULT_REFERENCE_SPP = 4096
DEFAULT_ENVIRONMENTS = (ASSETS_DIR / "env" / "overcast.exr", ASSETS_DIR / "env" / "clear_sky.exr")
DEFAULT_OUT_DIR = Path("out/compare")
DEFAULT_CONVERGENCE_SPP = (8, 16, 32, 64, 128)
# The same pixel filter for every render: a box-filtered (anti-aliased) reference would
# count the aliasing of centre-sampled test images at silhouettes as sampler error.
PIXEL_FILTER = "center"
PREVIEW_ROWS = 128  # the environment map's thumbnail in the figure

RendererFactory = Callable[[Scene, moderngl.Context], Renderer]
Progress = Callable[[str], None]
T = TypeVar("T")


# -- results -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CompareSettings:
    """What was compared, under which settings (shared by compare and convergence)."""

    samplers: tuple[str, ...]
    environments: tuple[Path, ...]
    grid: tuple[int, int]
    reference_spp: int
    seed: int
    visibility: str                  # for the samplers and the reference alike
    width: int
    height: int
    environment_scale: float         # the scene's, applied to every map
    environment_rotation_deg: float
    warmup: bool

    def to_dict(self) -> dict[str, Any]:
        return {"fsgl_version": fsgl.__version__, "samplers": list(self.samplers),
                "environments": [str(p) for p in self.environments], "grid": list(self.grid),
                "reference_spp": self.reference_spp, "seed": self.seed, "visibility": self.visibility,
                "width": self.width,
                "height": self.height, "environment_scale": self.environment_scale,
                "environment_rotation_deg": self.environment_rotation_deg,
                "pixel_filter": PIXEL_FILTER, "warmup": self.warmup,
                "relative_mse_epsilon": RELATIVE_MSE_EPSILON}


@dataclass(frozen=True)
class Metrics:
    """Errors of one image against the reference; ``*_object`` only over pixels covered by
    geometry (NaN when none is)."""

    rel_mse: float
    rmse: float
    flip: float
    rel_mse_object: float
    rmse_object: float
    flip_object: float

    def to_dict(self) -> dict[str, float | None]:
        return {name: _json_number(value) for name, value in vars(self).items()}


@dataclass(frozen=True)
class Measurement:
    """One sampler rendered once at one M: its errors and its render time (seconds)."""

    sampler: str
    spp: int
    metrics: Metrics
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {"sampler": self.sampler, "spp": self.spp, **self.metrics.to_dict(),
                "seconds": self.seconds}


@dataclass(frozen=True)
class SamplerResult:
    """A Measurement with its image (H, W, 3 linear) and per-pixel FLIP map (H, W)."""

    measurement: Measurement
    image: np.ndarray = field(repr=False)
    flip_map: np.ndarray = field(repr=False)

    @property
    def metrics(self) -> Metrics:
        return self.measurement.metrics

    @property
    def seconds(self) -> float:
        return self.measurement.seconds


@dataclass(frozen=True)
class MapComparison:
    """Everything rendered under one environment map."""

    environment: Path
    reference: np.ndarray = field(repr=False)
    reference_seconds: float
    object_mask: np.ndarray = field(repr=False)          # (H, W) bool, pixels covered by geometry
    environment_preview: np.ndarray = field(repr=False)  # small linear copy of the (scaled) map
    samplers: dict[str, SamplerResult]                   # in the order they were asked for

    @property
    def name(self) -> str:
        return self.environment.stem

    def to_dict(self) -> dict[str, Any]:
        return {"environment": str(self.environment), "reference_seconds": self.reference_seconds,
                "object_fraction": float(self.object_mask.mean()),
                "samplers": [s.measurement.to_dict() for s in self.samplers.values()]}


@dataclass(frozen=True)
class ComparisonResult:
    settings: CompareSettings
    spp: int
    maps: tuple[MapComparison, ...]

    def references(self) -> dict[Path, np.ndarray]:
        """The reference images by map, for ``convergence(..., references=...)``."""
        return {m.environment: m.reference for m in self.maps}

    def to_dict(self) -> dict[str, Any]:
        return {"settings": {**self.settings.to_dict(), "spp": self.spp},
                "maps": [m.to_dict() for m in self.maps]}


@dataclass(frozen=True)
class MapConvergence:
    environment: Path
    reference_seconds: float | None          # None: the reference was given, not rendered
    curves: dict[str, tuple[Measurement, ...]]  # per sampler, one Measurement per M

    @property
    def name(self) -> str:
        return self.environment.stem

    def to_dict(self) -> dict[str, Any]:
        return {"environment": str(self.environment), "reference_seconds": self.reference_seconds,
                "samplers": {name: [m.to_dict() for m in curve] for name, curve in self.curves.items()}}


@dataclass(frozen=True)
class ConvergenceResult:
    settings: CompareSettings
    spp_values: tuple[int, ...]
    maps: tuple[MapConvergence, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"settings": {**self.settings.to_dict(), "spp_values": list(self.spp_values)},
                "maps": [m.to_dict() for m in self.maps]}


# -- metrics -------------------------------------------------------------------------------------
def _extra(module: str) -> ModuleType:
    """A module of the optional `compare` dependencies, or a one-line FsglError naming it
    (so that `fsgl render` works without them)."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise FsglError(f"fsgl compare needs the Python module {module}: "
                        "pip install 'fsgl[compare]' (flip-evaluator, matplotlib)") from None


def check_extras() -> None:
    """Fail before rendering, not after, when flip-evaluator or matplotlib is missing."""
    for module in ("flip_evaluator", "matplotlib"):
        _extra(module)


def flip_parameters(reference: np.ndarray) -> dict[str, float]:
    """HDR-FLIP settings for one reference; {} lets FLIP choose them (from the reference alone,
    so all samplers under a map are judged at the same exposures).

    FLIP derives its exposure range from the reference's median and maximum luminance and
    aborts the whole process (C++ exit) when they are equal (a constant or black image);
    then one fixed exposure that maps the maximum to 1 is given instead."""
    y = luminance(np.maximum(reference, 0.0)).ravel()
    y_max, y_median = float(y.max()), float(np.median(y))
    if y_max > y_median * (1.0 + 1e-4):
        return {}
    exposure = -math.log2(y_max) if y_max > 0.0 else 0.0
    return {"startExposure": exposure, "stopExposure": exposure}


def _flip_input(image: np.ndarray) -> np.ndarray:
    """What FLIP's C++ side takes: contiguous float32, HDR values >= 0."""
    return np.ascontiguousarray(np.maximum(image, 0.0), dtype=np.float32)


def flip(image: np.ndarray, reference: np.ndarray, parameters: dict[str, float]) -> tuple[np.ndarray, float]:
    """Per-pixel HDR-FLIP map (H, W) and its mean.

    ``flip_evaluator.evaluate(reference, test, "HDR", applyMagma=False, parameters=...)``
    (flip-evaluator 1.x): linear RGB inputs, default 67 pixels per degree, ACES tone mapper,
    exposures from the reference (see flip_parameters)."""
    error_map, mean, _ = _extra("flip_evaluator").evaluate(_flip_input(reference), _flip_input(image), "HDR",
                                                           applyMagma=False, parameters=dict(parameters))
    return np.asarray(error_map, np.float32).reshape(reference.shape[:2]), float(mean)


def measure(image: np.ndarray, reference: np.ndarray, object_mask: np.ndarray,
            flip_params: dict[str, float]) -> tuple[Metrics, np.ndarray]:
    """Metrics of ``image`` against ``reference`` and the FLIP map they came from."""
    flip_map, flip_mean = flip(image, reference, flip_params)
    has_object = bool(object_mask.any())
    nan = float("nan")
    metrics = Metrics(
        rel_mse=relative_mse(image, reference), rmse=rmse(image, reference), flip=flip_mean,
        rel_mse_object=relative_mse(image, reference, object_mask) if has_object else nan,
        rmse_object=rmse(image, reference, object_mask) if has_object else nan,
        flip_object=float(flip_map[object_mask].mean()) if has_object else nan)
    return metrics, flip_map


def relative_squared_error(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per-pixel (H, W) (x − r)² / (r² + ε), averaged over channels: its mean is relative_mse."""
    x, r = np.asarray(image, np.float64), np.asarray(reference, np.float64)
    return ((x - r) ** 2 / (r ** 2 + RELATIVE_MSE_EPSILON)).mean(axis=-1)


# -- rendering -----------------------------------------------------------------------------------
def default_samplers() -> list[str]:
    """Every registered sampler except the reference, in registry order."""
    return [name for name in SAMPLERS if name != REFERENCE]


def parse_sampler_list(text: str) -> list[str]:
    """``"brdf, fs"`` -> ["brdf", "fs"]; FsglError for unknown or repeated names."""
    return check_samplers([part.strip() for part in text.split(",") if part.strip()])


def check_samplers(samplers: Sequence[str]) -> list[str]:
    names = list(samplers)
    if not names:
        raise FsglError(f"no samplers to compare; choose from {', '.join(SAMPLERS)}")
    for name in names:
        get_sampler(name)  # FsglError naming the choices
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise FsglError(f"sampler listed more than once: {', '.join(repeated)}")
    return names


def _check_environments(env_paths: Sequence[Path | str]) -> tuple[Path, ...]:
    paths = tuple(Path(p) for p in env_paths)
    if not paths:
        raise FsglError("no environment maps to compare under")
    for path in paths:  # fail before the first (long) reference render, not after
        if not path.is_file():
            raise FsglError(f"environment map not found: {path}")
    return paths


def _render(renderer: Renderer, sampler: str, spp: int, settings: CompareSettings) -> tuple[np.ndarray, float]:
    """The image and its wall-clock seconds (render() reads the image back, so the GL work
    is finished when it returns).

    With ``settings.warmup`` an untimed render first compiles the shader variant (M and the grid are
    compile-time constants) and lets the driver JIT it: on llvmpipe that costs more than the
    render itself, and only a render of the same size triggers all of it. A progressive
    sampler warms up with a single pass, which uses the same shader."""
    options = dict(pixel_filter=PIXEL_FILTER, visibility=settings.visibility)
    if settings.warmup:
        warm_spp = min(spp, REFERENCE_PASS_SPP) if get_sampler(sampler).progressive else spp
        renderer.render(sampler, warm_spp, settings.grid, settings.seed, **options)
    start = time.perf_counter()
    image = renderer.render(sampler, spp, settings.grid, settings.seed, **options)
    return image, time.perf_counter() - start


def _object_mask(renderer: Renderer) -> np.ndarray:
    gbuffer = renderer.gbuffer()
    try:
        return gbuffer.read("position")[..., 3] > 0  # w = 1 where geometry was rasterised
    finally:
        gbuffer.release()


def _preview(radiance: np.ndarray, rows: int = PREVIEW_ROWS) -> np.ndarray:
    """Box-downsampled copy of an environment map, at most ``rows`` high."""
    step = max(1, math.ceil(radiance.shape[0] / rows))
    h, w = (radiance.shape[0] // step) * step, (radiance.shape[1] // step) * step
    blocks = radiance[:h, :w].reshape(h // step, step, w // step, step, -1)
    return blocks.mean(axis=(1, 3)).astype(np.float32)


def _for_each_map(scene: Scene, env_paths: Iterable[Path], renderer_factory: RendererFactory,
                  ctx: moderngl.Context | None, work: Callable[[Path, Renderer], T]) -> tuple[T, ...]:
    """``work(path, renderer)`` for each map with a Renderer of the scene under it; one GL
    context for all (created and released here unless given)."""
    context = create_headless_context() if ctx is None else ctx
    results = []
    try:
        for path in env_paths:
            environment = replace(scene.environment, path=path, constant=None)  # keeps rotation, scale
            renderer = renderer_factory(scene.with_overrides(environment=environment), context)
            try:
                results.append(work(path, renderer))
            finally:
                renderer.release()
    finally:
        if ctx is None:
            context.release()
    return tuple(results)


def _settings(scene: Scene, samplers: Sequence[str], env_paths: Sequence[Path | str],
              grid: tuple[int, int], reference_spp: int, seed: int, warmup: bool,
              visibility: str) -> CompareSettings:
    """Validated settings; every check runs before anything renders."""
    _extra("flip_evaluator")
    return CompareSettings(tuple(check_samplers(samplers)), _check_environments(env_paths),
                           check_grid(cast(tuple[int, int], tuple(grid))), check_spp(reference_spp), int(seed),
                           check_visibility(visibility), scene.camera.width, scene.camera.height, scene.environment.scale,
                           scene.environment.rotation_deg, bool(warmup))


def _reference(renderer: Renderer, settings: CompareSettings, progress: Progress | None,
               label: str) -> tuple[np.ndarray, float]:
    image, seconds = _render(renderer, REFERENCE, settings.reference_spp, settings)
    _report(progress, f"{label}: {REFERENCE} M={settings.reference_spp} {seconds:.2f} s")
    return image, seconds


def _report(progress: Progress | None, message: str) -> None:
    if progress is not None:
        progress(message)


def compare(scene: Scene, samplers: Sequence[str], env_paths: Sequence[Path | str],
            spp: int = DEFAULT_SPP, grid: tuple[int, int] = DEFAULT_GRID,
            reference_spp: int = DEFAULT_REFERENCE_SPP, seed: int = 0,
            renderer_factory: RendererFactory = Renderer, *, ctx: moderngl.Context | None = None,
            warmup: bool = True, progress: Progress | None = None,
            visibility: str = DEFAULT_VISIBILITY) -> ComparisonResult:
    """Render ``scene`` under each map with the reference and each sampler at M = ``spp``
    and measure each sampler's errors against the reference.

    ``renderer_factory(scene, ctx)`` builds the Renderer of a map (a test seam); ``warmup``
    compiles each shader before its render is timed (see _render); ``progress`` receives a
    line per render."""
    settings = _settings(scene, samplers, env_paths, grid, reference_spp, seed, warmup, visibility)
    spp = check_spp(spp)

    def one_map(path: Path, renderer: Renderer) -> MapComparison:
        reference, reference_seconds = _reference(renderer, settings, progress, path.stem)
        mask = _object_mask(renderer)
        flip_params = flip_parameters(reference)
        results = {}
        for name in settings.samplers:
            image, seconds = _render(renderer, name, spp, settings)
            metrics, flip_map = measure(image, reference, mask, flip_params)
            results[name] = SamplerResult(Measurement(name, spp, metrics, seconds), image, flip_map)
            _report(progress, f"{path.stem}: {name} M={spp} {seconds:.2f} s relMSE {metrics.rel_mse:.3e}")
        return MapComparison(path, reference, reference_seconds, mask,
                             _preview(renderer.envmap.radiance), results)

    maps = _for_each_map(scene, settings.environments, renderer_factory, ctx, one_map)
    return ComparisonResult(settings, spp, maps)


def convergence(scene: Scene, samplers: Sequence[str], env_paths: Sequence[Path | str],
                spp_values: Sequence[int], grid: tuple[int, int] = DEFAULT_GRID,
                reference_spp: int = DEFAULT_REFERENCE_SPP, seed: int = 0,
                renderer_factory: RendererFactory = Renderer, *, ctx: moderngl.Context | None = None,
                warmup: bool = True, progress: Progress | None = None,
                references: dict[Path, np.ndarray] | None = None,
                visibility: str = DEFAULT_VISIBILITY) -> ConvergenceResult:
    """Errors of each sampler at each M in ``spp_values`` under each map.

    ``references`` (e.g. ``ComparisonResult.references()``) supplies reference images by
    map path so they are not rendered again; images are not kept, only Measurements."""
    settings = _settings(scene, samplers, env_paths, grid, reference_spp, seed, warmup, visibility)
    values = tuple(sorted({check_spp(m) for m in spp_values}))
    if not values:
        raise FsglError("no sample counts for the convergence plot")
    references = {Path(p): image for p, image in (references or {}).items()}
    shape = (settings.height, settings.width, 3)
    for path, image in references.items():
        if image.shape != shape:
            raise FsglError(f"reference image for {path} is {image.shape}, the scene renders {shape}")

    def one_map(path: Path, renderer: Renderer) -> MapConvergence:
        reference_seconds: float | None = None
        reference = references.get(path)
        if reference is None:
            reference, reference_seconds = _reference(renderer, settings, progress, path.stem)
        mask = _object_mask(renderer)
        flip_params = flip_parameters(reference)
        curves = {}
        for name in settings.samplers:
            curve = []
            for m in values:
                image, seconds = _render(renderer, name, m, settings)
                curve.append(Measurement(name, m, measure(image, reference, mask, flip_params)[0], seconds))
            curves[name] = tuple(curve)
            _report(progress, f"{path.stem}: {name} convergence over M={','.join(map(str, values))}")
        return MapConvergence(path, reference_seconds, curves)

    maps = _for_each_map(scene, settings.environments, renderer_factory, ctx, one_map)
    return ConvergenceResult(settings, values, maps)


# -- outputs -------------------------------------------------------------------------------------
def _json_number(value: float) -> float | None:
    """JSON has no NaN: a metric that does not exist (no geometry in view) is null."""
    return value if math.isfinite(value) else None


def write_json(result: ComparisonResult | ConvergenceResult, path: Path) -> None:
    """Settings and every Measurement (no images) as indented JSON."""
    text = json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n"
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_figure(result: ComparisonResult, path: Path, exposure: float = 0.0,
                 error: str = "relative") -> None:
    """The Figure-1 style PNG: per map a row of tonemapped renders (reference first) and
    under it their false-colour error images, ``error`` = "relative" (squared error, log
    scale) or "flip" (HDR-FLIP, 0..1); ``exposure`` in stops."""
    _extra("matplotlib")  # imported only when a figure is wanted
    from fsgl.plots import comparison_figure

    figure = comparison_figure(result, exposure, error)
    write_atomically(path, lambda tmp: figure.savefig(tmp, format="png"))


def plot_convergence(result: ConvergenceResult, path: Path) -> None:
    """relMSE against M, log–log, one line per sampler, one panel per map, as PNG."""
    _extra("matplotlib")
    from fsgl.plots import convergence_figure

    figure = convergence_figure(result)
    write_atomically(path, lambda tmp: figure.savefig(tmp, format="png"))


def _number(value: float, spec: str) -> str:
    return format(value, spec) if math.isfinite(value) else "n/a"


def format_table(result: ComparisonResult) -> str:
    """One row per (map, sampler) and one per map's reference (its time only)."""
    headers = ["map", "sampler", "M", "relMSE", "relMSE obj", "RMSE", "FLIP", "FLIP obj", "seconds"]
    rows = []
    for m in result.maps:
        rows.append([m.name, REFERENCE, str(result.settings.reference_spp), *["-"] * 5,
                     f"{m.reference_seconds:.3f}"])
        for s in m.samplers.values():
            x = s.metrics
            rows.append([m.name, s.measurement.sampler, str(s.measurement.spp),
                         _number(x.rel_mse, ".3e"), _number(x.rel_mse_object, ".3e"),
                         _number(x.rmse, ".3e"), _number(x.flip, ".4f"), _number(x.flip_object, ".4f"),
                         f"{s.seconds:.3f}"])
    widths = [max(len(row[i]) for row in [headers, *rows]) for i in range(len(headers))]
    left = 2  # the name columns are left-aligned, the numbers right-aligned

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i < left else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([line(headers), line(["-" * w for w in widths]), *map(line, rows)])


# -- command line --------------------------------------------------------------------------------
def parse_spp_list(text: str) -> tuple[int, ...]:
    """``"8,16,32"`` -> (8, 16, 32), sorted, each at least 1 (argparse type)."""
    try:
        values = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole numbers such as 8,16,32, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected sample counts of at least 1, got {text!r}")
    return tuple(sorted(set(values)))


def add_compare_parser(subparsers: Any) -> None:
    """Add ``compare`` and its options to an argparse subparsers object."""
    # fsgl.cli imports this module: importing it here, not at the top, avoids the cycle.
    from fsgl.cli import _finite_float, _positive_int, parse_grid

    default_envs = " ".join(p.name for p in DEFAULT_ENVIRONMENTS)
    parser = subparsers.add_parser(
        "compare", help="samplers against the reference at equal M: figure, table, JSON",
        description="Render a scene with the reference and several samplers at equal M under "
                    "several environment maps; write a figure (compare.png), metrics "
                    "(compare.json, printed as a table) and optionally a convergence plot.")
    parser.add_argument("scene", nargs="?", type=Path, default=None,
                        help="scene TOML (default: the embedded default scene)")
    parser.add_argument("--samplers", default=None,
                        help=f"comma-separated samplers (default: {','.join(default_samplers())})")
    parser.add_argument("--env", type=Path, nargs="+", default=None, metavar="MAP",
                        help=f"environment maps, one figure row each; give SCENE before --env "
                             f"(default: {default_envs})")
    parser.add_argument("--spp", type=_positive_int, default=DEFAULT_SPP,
                        help=f"M, samples per pixel of every sampler (default {DEFAULT_SPP})")
    parser.add_argument("--grid", type=parse_grid, default=DEFAULT_GRID, help="R1xR2 grid (default 16x64)")
    parser.add_argument("--visibility", default=DEFAULT_VISIBILITY, choices=list(VISIBILITY_MODES),
                        help=f"shadow test of every render, the reference's too (default {DEFAULT_VISIBILITY})")
    parser.add_argument("--reference-spp", type=_positive_int, default=DEFAULT_REFERENCE_SPP,
                        help=f"samples per pixel of the reference (default {DEFAULT_REFERENCE_SPP})")
    parser.add_argument("--width", type=_positive_int, help="image width (default: the scene's)")
    parser.add_argument("--height", type=_positive_int, help="image height (default: the scene's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR,
                        help=f"output folder, created if missing (default {DEFAULT_OUT_DIR})")
    parser.add_argument("--convergence", type=parse_spp_list, default=None, metavar="M,M,...",
                        help="also plot error against these M (e.g. "
                             f"{','.join(map(str, DEFAULT_CONVERGENCE_SPP))}): convergence.png/.json")
    parser.add_argument("--exposure", type=_finite_float, default=0.0, help="figure exposure in stops")
    parser.add_argument("--error-map", choices=["relative", "flip"], default="relative",
                        help="false-colour error images: relative squared error or FLIP (default relative)")
    parser.add_argument("--no-warmup", action="store_true",
                        help="time each render cold, shader compilation included (halves the renders)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def prepare_out_dir(path: Path) -> Path:
    """Create the output folder (and its parents) or fail with a one-line FsglError."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FsglError(f"cannot create output folder {path}: {exc.strerror or exc}") from None
    return path


def cmd_compare(args: argparse.Namespace) -> int:
    """Run `fsgl compare`; every check (samplers, maps, output folder) precedes rendering."""
    from fsgl.scene import load_scene

    check_extras()
    samplers = parse_sampler_list(args.samplers) if args.samplers is not None else default_samplers()
    env_paths = _check_environments(args.env or DEFAULT_ENVIRONMENTS)
    out_dir = prepare_out_dir(args.out_dir)
    scene = load_scene(args.scene or DEFAULT_SCENE).with_overrides(width=args.width, height=args.height)
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    common = dict(grid=args.grid, reference_spp=args.reference_spp, seed=args.seed,
                  warmup=not args.no_warmup, progress=progress, visibility=args.visibility)
    ctx = create_headless_context()  # one context for the comparison and the convergence runs
    try:
        result = compare(scene, samplers, env_paths, args.spp, ctx=ctx, **common)
        curves = (convergence(scene, samplers, env_paths, args.convergence, ctx=ctx,
                              references=result.references(), **common)
                  if args.convergence else None)
    finally:
        ctx.release()
    outputs = [out_dir / "compare.png", out_dir / "compare.json"]
    write_figure(result, outputs[0], args.exposure, args.error_map)
    write_json(result, outputs[1])
    if curves is not None:
        outputs += [out_dir / "convergence.png", out_dir / "convergence.json"]
        plot_convergence(curves, outputs[2])
        write_json(curves, outputs[3])
    print(format_table(result))
    for path in outputs:
        print(f"wrote {path}")
    return 0
