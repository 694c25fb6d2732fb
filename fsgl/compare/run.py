"""The renders and measurements of `fsgl compare`: compare() at one M, convergence() over M.

Every sampler renders the same scene, pixel centres only, at the same M; errors are
measured against `reference` rendered with ``reference_spp`` samples under each map.
One Renderer (geometry, BVH, environment uploaded once) serves all renders of a map.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable, Iterable, Sequence, TypeVar, cast

import moderngl
import numpy as np

from fsgl.compare.extras import extra
from fsgl.compare.results import (PIXEL_FILTER, REFERENCE, CompareSettings, ComparisonResult, ConvergenceResult,
                                  MapComparison, MapConvergence, Measurement, Metrics, SamplerResult)
from fsgl.defaults import (COMPARE_REFERENCE_SPP, DEFAULT_AA, DEFAULT_GRID, DEFAULT_SEED, DEFAULT_SPP, DEFAULT_VISIBILITY,
                           REFERENCE_PASS_SPP)
from fsgl.errors import FsglError
from fsgl.gl import create_headless_context
from fsgl.metrics import flip, flip_parameters, relative_mse, rmse
from fsgl.renderer import Renderer
from fsgl.sampling import SAMPLERS, get_sampler
from fsgl.scene import Scene
from fsgl.settings import RenderSettings, check_aa, check_grid, check_spp
from fsgl.visibility import check_visibility

PREVIEW_ROWS = 128  # the environment map's thumbnail in the figure

RendererFactory = Callable[[Scene, moderngl.Context], Renderer]
Progress = Callable[[str], None]
T = TypeVar("T")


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


def default_samplers() -> list[str]:
    """Every registered sampler except the reference, in registry order."""
    return [name for name in SAMPLERS if name != REFERENCE]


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


def check_environments(env_paths: Sequence[Path | str]) -> tuple[Path, ...]:
    """The maps as Paths; FsglError when there are none or one is missing."""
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
    render_settings = RenderSettings(sampler, spp, settings.grid, settings.seed, settings.visibility,
                                     pixel_filter=PIXEL_FILTER, aa=settings.aa)
    if settings.warmup:
        warm_spp = min(spp, REFERENCE_PASS_SPP) if get_sampler(sampler).progressive else spp
        renderer.render(replace(render_settings, spp=warm_spp))
    start = time.perf_counter()
    image = renderer.render(render_settings)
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
    extra("flip_evaluator")
    return CompareSettings(tuple(check_samplers(samplers)), check_environments(env_paths),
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
            reference_spp: int = COMPARE_REFERENCE_SPP, seed: int = DEFAULT_SEED,
            renderer_factory: RendererFactory = Renderer, *, ctx: moderngl.Context | None = None,
            warmup: bool = True, progress: Progress | None = None,
            visibility: str = DEFAULT_VISIBILITY, aa: int = DEFAULT_AA) -> ComparisonResult:
    """Render ``scene`` under each map with the reference and each sampler at M = ``spp``
    and measure each sampler's errors against the reference.

    ``renderer_factory(scene, ctx)`` builds the Renderer of a map (a test seam); ``warmup``
    compiles each shader before its render is timed (see _render); ``progress`` receives a
    line per render."""
    settings = replace(_settings(scene, samplers, env_paths, grid, reference_spp, seed, warmup, visibility),
                       aa=check_aa(aa))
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
                reference_spp: int = COMPARE_REFERENCE_SPP, seed: int = DEFAULT_SEED,
                renderer_factory: RendererFactory = Renderer, *, ctx: moderngl.Context | None = None,
                warmup: bool = True, progress: Progress | None = None,
                references: dict[Path, np.ndarray] | None = None,
                visibility: str = DEFAULT_VISIBILITY, aa: int = DEFAULT_AA) -> ConvergenceResult:
    """Errors of each sampler at each M in ``spp_values`` under each map.

    ``references`` (e.g. ``ComparisonResult.references()``) supplies reference images by
    map path so they are not rendered again; images are not kept, only Measurements."""
    settings = replace(_settings(scene, samplers, env_paths, grid, reference_spp, seed, warmup, visibility),
                       aa=check_aa(aa))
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
                metrics = measure(image, reference, mask, flip_params)[0]
                curve.append(Measurement(name, m, metrics, seconds))
                _report(progress, f"{path.stem}: {name} M={m} {seconds:.2f} s relMSE {metrics.rel_mse:.3e} "
                                  f"(convergence)")
            curves[name] = tuple(curve)
        return MapConvergence(path, reference_seconds, curves)

    maps = _for_each_map(scene, settings.environments, renderer_factory, ctx, one_map)
    return ConvergenceResult(settings, values, maps)
