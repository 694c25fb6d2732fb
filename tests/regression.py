"""Image-diff regression tests: the cases, the golden EXRs, two comparisons and a report.

Every sampler × visibility mode × map renders the default scene at WIDTH × HEIGHT. Each
case has up to three goldens under tests/golden/<visibility>/<map>/:

- ``<sampler>.exr``: the render with GOLDEN_SEED, to which `compare_tight` holds a render
  with the same seed (every channel within TIGHT_RTOL·|g| + TIGHT_ATOL, at most
  TIGHT_MAX_OUTLIERS pixels excepted);
- for a random sampler (one whose image depends on the seed) ``<sampler>.mean.exr`` and
  ``<sampler>.var.exr``: per-pixel mean and unbiased variance of the K renders with
  STAT_SEEDS, against which `compare_statistical` tests T renders with TEST_SEEDS (a
  two-sample t test per pixel and channel, Bonferroni over the pixels, and a z test of
  each channel's image sum): what is left when a change of random numbers is allowed.

``python tools/update_goldens.py`` re-renders them; tests/test_regression.py runs the
suite and its self-test (planted regressions). Needs the test extras (scipy) and, to write
a failure report, the compare extras (flip-evaluator, matplotlib).
"""

from __future__ import annotations

import datetime
import hashlib
import html
import json
import math
import os
from dataclasses import dataclass, field, replace
from itertools import product
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import moderngl
import numpy as np
from scipy import stats

import fsgl
from fsgl.atomic import write_atomically
from fsgl.defaults import DEFAULT_AA
from fsgl.errors import FsglError
from fsgl.image_io import read_image, write_image
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE, GLOSSY_SCENE
from fsgl.sampling import SAMPLERS
from fsgl.scene import Scene, load_scene
from fsgl.visibility import MODES

# -- the cases -----------------------------------------------------------------------------------
# Every registered visibility mode and sampler has goldens: a new one needs a
# `python tools/update_goldens.py --cases <name>` (test_regression checks the manifest).
VISIBILITY_MODES = tuple(MODES)
MAPS = ("overcast", "clear_sky")  # assets/env/<name>.exr under the default scene's scale
WIDTH, HEIGHT = 64, 48             # small: the suite runs in about a minute on llvmpipe
GOLDEN_REFERENCE_SPP = 256  # `reference` (4 progressive passes); others their default M
GOLDEN_SEED = 0                    # the seed of <sampler>.exr and of the tight comparison
STAT_SEEDS = tuple(range(1000, 1032))  # K = 32 renders for the mean and variance images
# T = 4 renders for the statistical test, independent of the K golden ones; the first is
# the tight test's render (RendererPool renders each case and seed once).
TEST_SEEDS = (GOLDEN_SEED, 1, 2, 3)
GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
MANIFEST = "manifest.json"

# Tight comparison (same seed). A pixel passes when every channel has
# |x − g| <= RTOL·|g| + ATOL: float rounding, fused multiply-adds and transcendental
# precision typically differ between drivers by ~1e-6 relative, far below RTOL; ATOL covers black
# pixels. Up to TIGHT_MAX_OUTLIERS pixels may differ more (a grazing shadow ray or a
# threshold decision of a grid sampler can flip under another driver's rounding).
TIGHT_RTOL = 1e-4
TIGHT_ATOL = 1e-6
TIGHT_MAX_OUTLIERS = 3   # 0.1 % of the 3072 pixels

# The tight rule holds between machines whose GLSL built-ins give the same bits: llvmpipe
# evaluates sin, exp, log, ... as polynomials, with fused multiply-adds where the CPU has
# them (x86-64 since 2013: AVX2 and FMA) and without elsewhere, which moves the last bit of
# most results, and a grid sampler's threshold decisions with them. Vector width (128 or
# 256 bits) and AVX-512 do not change them. A golden records the fingerprint of the
# built-ins it was rendered with; where this machine's differs, the tight test does not
# apply (the statistical test does).
FINGERPRINT_INPUTS = 1024

# Statistical comparison (other seeds). The false-alarm rate of one case, split evenly
# between the per-pixel family and the three channel sums: 1e-3 per case keeps the whole
# suite (12 random cases) near 1 %. The variance floor lets pixels that no seed changes
# (the background) be tested as tightly as TIGHT_*.
STAT_ALPHA = 1e-3
STAT_VARIANCE_FLOOR_RTOL = TIGHT_RTOL
STAT_VARIANCE_FLOOR_ATOL = TIGHT_ATOL


# The scenes of the suite: the default (every visibility mode) and its glossy variant
# (conductors and pbr, exact visibility), by the name a case and its golden folder carry.
SCENES: dict[str, Path] = {"default": DEFAULT_SCENE, "glossy": GLOSSY_SCENE}
GLOSSY_VISIBILITY_MODES = ("exact",)


@dataclass(frozen=True)
class Case:
    """One regression case: a sampler under one visibility mode and map, in one of SCENES."""

    sampler: str
    environment: str
    visibility: str = "exact"
    scene: str = "default"

    @property
    def name(self) -> str:
        prefix = "" if self.scene == "default" else f"{self.scene}-"
        return f"{prefix}{self.visibility}-{self.environment}-{self.sampler}"

    @property
    def spp(self) -> int:
        return GOLDEN_REFERENCE_SPP if self.sampler == "reference" else SAMPLERS[self.sampler].default_spp

    def golden_paths(self, golden_dir: Path) -> dict[str, Path]:
        """``image`` (GOLDEN_SEED), ``mean`` and ``var`` (random samplers only)."""
        folder = (golden_dir if self.scene == "default" else golden_dir / self.scene) / self.visibility / self.environment
        return {kind: folder / f"{self.sampler}{suffix}.exr"
                for kind, suffix in (("image", ""), ("mean", ".mean"), ("var", ".var"))}


def cases() -> list[Case]:
    """Every visibility mode × map × sampler of the default scene, in that nesting order, then
    the glossy scene's."""
    return ([Case(sampler, env, visibility) for visibility, env, sampler in product(VISIBILITY_MODES, MAPS, SAMPLERS)]
            + [Case(sampler, env, visibility, "glossy")
               for visibility, env, sampler in product(GLOSSY_VISIBILITY_MODES, MAPS, SAMPLERS)])


def iter_cases(pattern: str | None = None) -> Iterator[Case]:
    """The cases whose name contains ``pattern`` (all when None)."""
    return (case for case in cases() if pattern is None or pattern in case.name)


def suite_settings() -> dict[str, Any]:
    """What a golden depends on besides the code; the manifest records it and the tests
    refuse goldens made under other settings."""
    return {"width": WIDTH, "height": HEIGHT, "scene": DEFAULT_SCENE.name,
            "scenes": {name: path.name for name, path in SCENES.items()},
            "glossy_visibility_modes": list(GLOSSY_VISIBILITY_MODES), "maps": list(MAPS),
            "visibility_modes": list(VISIBILITY_MODES), "samplers": list(SAMPLERS),
            "spp": {name: Case(name, MAPS[0]).spp for name in SAMPLERS},
            "golden_seed": GOLDEN_SEED, "stat_seeds": list(STAT_SEEDS), "aa": REGRESSION_AA}


def check_manifest(manifest: dict[str, Any]) -> list[str]:
    """What keeps stored goldens from serving this suite (empty: nothing)."""
    problems = []
    if manifest.get("settings") != suite_settings():
        problems.append("the goldens were made under other settings "
                        f"({manifest.get('settings')} != {suite_settings()})")
    missing = sorted({case.name for case in cases()} - set(manifest.get("cases", {})))
    if missing:
        problems.append(f"no goldens for {', '.join(missing)}")
    return problems


def builtin_fingerprint(ctx: moderngl.Context) -> str:
    """12 hex digits of the bits of GLSL's sin, cos, exp, log, pow and atan on fixed
    arguments (tests/glsl/builtin_fingerprint.comp) under ``ctx``'s driver."""
    from fsgl.gl import ShaderLoader
    from fsgl.gl.bindings import BINDING_FREE

    program = ShaderLoader(ctx).compute(str(Path(__file__).resolve().parent / "glsl" / "builtin_fingerprint.comp"),
                                        {"FINGERPRINT_INPUTS": FINGERPRINT_INPUTS})
    results = ctx.buffer(reserve=6 * 4 * FINGERPRINT_INPUTS)
    try:
        results.bind_to_storage_buffer(BINDING_FREE)
        program.run(FINGERPRINT_INPUTS // 64)
        return hashlib.sha256(results.read()).hexdigest()[:12]
    finally:
        results.release()


# -- rendering -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Plant:
    """A deliberate fault for the self-test: a change of the scene (before the Renderer is
    made) and/or of the Renderer (once, after)."""

    name: str
    change_scene: Callable[[Scene], Scene] | None = None
    change_renderer: Callable[[Renderer], None] | None = None


def case_scene(case: Case, plant: Plant | None = None) -> Scene:
    """The case's scene at WIDTH × HEIGHT lit by the case's map (the scene's own scale and
    rotation), with the plant's change if any."""
    scene = load_scene(SCENES[case.scene])
    environment = replace(scene.environment, path=ASSETS_DIR / "env" / f"{case.environment}.exr")
    scene = scene.with_overrides(width=WIDTH, height=HEIGHT, environment=environment)
    return plant.change_scene(scene) if plant is not None and plant.change_scene else scene


class RendererPool:
    """One Renderer per (map, visibility mode, plant) on a shared context, so that geometry,
    BVH and environment are uploaded once for all samplers and seeds; and each render of
    a case, plant and seed once (`render`): the tight test's is the statistical test's first."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._renderers: dict[tuple[str, str, str, str], Renderer] = {}
        self._images: dict[tuple[str, str, int], np.ndarray] = {}

    def get(self, case: Case, plant: Plant | None = None) -> Renderer:
        key = (case.scene, case.environment, case.visibility, plant.name if plant is not None else "")
        if key not in self._renderers:
            renderer = Renderer(case_scene(case, plant), self.ctx)
            if plant is not None and plant.change_renderer is not None:
                plant.change_renderer(renderer)
            self._renderers[key] = renderer
        return self._renderers[key]

    def render(self, case: Case, seed: int, plant: Plant | None = None) -> np.ndarray:
        """`render_case` of the case with the plant, kept (read-only) for the next ask."""
        key = (case.name, plant.name if plant is not None else "", seed)
        if key not in self._images:
            image = render_case(self.get(case, plant), case, seed)
            image.flags.writeable = False
            self._images[key] = image
        return self._images[key]

    def moments(self, case: Case, seeds: Iterable[int], plant: Plant | None = None) -> Moments:
        return Moments.of(self.render(case, seed, plant) for seed in seeds)

    def release(self) -> None:
        for renderer in self._renderers.values():
            renderer.release()
        self._renderers.clear()
        self._images.clear()


# Anti-aliasing of every case: the default's, so that the goldens hold the images users
# get; recorded in the manifest's settings, so that a new default asks for new goldens.
REGRESSION_AA = DEFAULT_AA


def render_case(renderer: Renderer, case: Case, seed: int) -> np.ndarray:
    return renderer.render(case.sampler, case.spp, seed=seed, visibility=case.visibility, aa=REGRESSION_AA)


@dataclass(frozen=True)
class Moments:
    """Per-pixel mean and unbiased variance (H, W, 3) of ``count`` independent renders."""

    mean: np.ndarray = field(repr=False)
    var: np.ndarray = field(repr=False)
    count: int

    @staticmethod
    def of(renders: Iterable[np.ndarray]) -> "Moments":
        stack = np.stack(list(renders)).astype(np.float64)  # float64: no cancellation in var
        if len(stack) < 2:
            raise FsglError("moments need at least two renders")
        return Moments(stack.mean(axis=0), stack.var(axis=0, ddof=1), len(stack))


def render_moments(renderer: Renderer, case: Case, seeds: Iterable[int]) -> Moments:
    return Moments.of(render_case(renderer, case, seed) for seed in seeds)


@dataclass(frozen=True)
class Golden:
    """A case's goldens: the GOLDEN_SEED render and, for a random sampler, the moments of
    the STAT_SEEDS renders (None for a deterministic one)."""

    image: np.ndarray = field(repr=False)
    moments: Moments | None = None

    @property
    def random(self) -> bool:
        return self.moments is not None


def render_golden(renderer: Renderer, case: Case) -> Golden:
    """The GOLDEN_SEED render, and the STAT_SEEDS moments when another seed changes it."""
    image = render_case(renderer, case, GOLDEN_SEED)
    if np.array_equal(render_case(renderer, case, STAT_SEEDS[0]), image):
        return Golden(image)  # the sampler ignores the seed
    return Golden(image, render_moments(renderer, case, STAT_SEEDS))


def write_golden(golden: Golden, case: Case, golden_dir: Path) -> None:
    paths = case.golden_paths(golden_dir)
    paths["image"].parent.mkdir(parents=True, exist_ok=True)
    write_image(paths["image"], golden.image)
    for kind in ("mean", "var"):
        if golden.moments is not None:
            write_image(paths[kind], getattr(golden.moments, kind))
        else:
            paths[kind].unlink(missing_ok=True)  # a sampler that stopped being random


def read_golden(case: Case, golden_dir: Path | None = None) -> Golden:
    """The stored goldens of ``case`` (default folder GOLDEN_DIR); FsglError naming the
    update command when absent."""
    paths = case.golden_paths(golden_dir or GOLDEN_DIR)
    if not paths["image"].is_file():
        raise FsglError(f"no golden for {case.name} ({paths['image']}): run python tools/update_goldens.py")
    image = read_image(paths["image"])[..., :3]
    if not paths["mean"].is_file():
        return Golden(image)
    moments = Moments(read_image(paths["mean"])[..., :3], read_image(paths["var"])[..., :3], len(STAT_SEEDS))
    return Golden(image, moments)


def read_manifest(golden_dir: Path | None = None) -> dict[str, Any]:
    path = (golden_dir or GOLDEN_DIR) / MANIFEST
    if not path.is_file():
        raise FsglError(f"no {path}: run python tools/update_goldens.py")
    return json.loads(path.read_text(encoding="utf-8"))


def write_manifest(golden_dir: Path, case_info: dict[str, dict[str, Any]]) -> None:
    """The suite's settings and per case what tools/update_goldens.py recorded: whether
    it is random, its files and the GL driver that rendered it."""
    data = {"fsgl_version": fsgl.__version__, "settings": suite_settings(), "cases": case_info}
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    write_atomically(golden_dir / MANIFEST, lambda tmp: tmp.write_text(text, encoding="utf-8"))


# -- comparisons ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Verdict:
    """The outcome of one comparison: the test statistic, the threshold it must not
    exceed, and per pixel and channel a score that fails above 1 (for the report)."""

    case: str
    kind: str            # "tight" or "statistical"
    statistic: float
    threshold: float
    summary: str         # one line with the numbers behind the statistic
    score: np.ndarray = field(repr=False)   # (H, W, 3)

    @property
    def flagged(self) -> np.ndarray:
        """(H, W) pixels with a channel's score above 1."""
        return (self.score > 1.0).any(axis=-1)

    @property
    def passed(self) -> bool:
        return self.statistic <= self.threshold

    @property
    def margin(self) -> float:
        """statistic / threshold: > 1 fails, and by how much."""
        return self.statistic / self.threshold if self.threshold > 0 else math.inf

    def __str__(self) -> str:
        state = "ok" if self.passed else "FAILED"
        return f"{self.case} [{self.kind}] {state}: {self.summary}"


def compare_tight(case: Case, image: np.ndarray, golden: np.ndarray) -> Verdict:
    """Same seed, same image: the statistic is the number of pixels with a channel
    outside RTOL·|g| + ATOL; at most TIGHT_MAX_OUTLIERS may be."""
    x, g = np.asarray(image, np.float64), np.asarray(golden, np.float64)
    _check_shapes(case, x, g)
    excess = np.abs(x - g) / (TIGHT_RTOL * np.abs(g) + TIGHT_ATOL)  # > 1 fails
    flagged = (excess > 1.0).any(axis=-1)
    rel = np.abs(x - g) / np.maximum(np.abs(g), TIGHT_ATOL)
    summary = (f"{int(flagged.sum())} of {flagged.size} pixels outside {TIGHT_RTOL:g}·|g| + {TIGHT_ATOL:g} "
               f"(at most {TIGHT_MAX_OUTLIERS} allowed); largest relative difference {rel.max():.2e}, "
               f"mean ratio {x.sum() / g.sum():.6f}")
    return Verdict(case.name, "tight", float(flagged.sum()), float(TIGHT_MAX_OUTLIERS), summary, excess)


@dataclass(frozen=True)
class StatisticalTest:
    """The t of every pixel and channel with its degrees of freedom and critical value,
    and the z of each channel's image sum."""

    t: np.ndarray            # (H, W, 3)
    dof: int                 # T + K − 2
    t_critical: float        # |t| above this rejects (Bonferroni over the pixels)
    channel_z: np.ndarray    # (3,)
    z_critical: float

    @property
    def pixel_ratio(self) -> float:
        """max |t| / t_critical over pixels and channels: > 1 fails."""
        return float(np.abs(self.t).max() / self.t_critical)

    @property
    def sum_ratio(self) -> float:
        return float(np.abs(self.channel_z).max() / self.z_critical)

    @property
    def p_min(self) -> float:
        return float(2.0 * stats.t.sf(np.abs(self.t).max(), self.dof))


def neighbourhood_variance(var: np.ndarray) -> np.ndarray:
    """The largest variance of each pixel's 3×3 neighbourhood, where the pixel varies at all.

    A pixel whose value jumps on a rare event (an occluder hit by 1 of M samples, the sun)
    has a two-point distribution; with probability (1 − q)^K all K golden renders missed
    it, and the golden variance is mere rounding noise there. Neighbouring pixels see the
    same events at similar rates, so their variance bounds the pixel's: a conservative
    estimate under the null hypothesis. Pixels that no seed changes (variance exactly 0:
    the background) keep it, so they stay tightly tested."""
    from scipy.ndimage import maximum_filter

    var = np.asarray(var, np.float64)
    return np.where(var > 0.0, maximum_filter(var, size=(3, 3, 1), mode="nearest"), var)


def statistical_test(test: Moments, golden: Moments, alpha: float = STAT_ALPHA) -> StatisticalTest:
    """Two-sample t test per pixel and channel of T test renders (seeds of their own)
    against the K golden renders, as in Jung, Hanika and Dachsbacher, "Detecting bias in
    Monte Carlo renderers using Welch's t-test" (JCGT 2020) and Mitsuba 3's render tests.

    The null hypothesis is that only the random numbers changed, so both sides are draws
    of one distribution, with one variance, which the test pools:
    s² = ((T − 1)·s_T² + (K − 1)·s_K²) / (T + K − 2), t = (x̄_T − x̄_K) / (s·√(1/T + 1/K)),
    Student's t with T + K − 2 degrees of freedom for Gaussian pixels (Welch's unpooled
    form with Satterthwaite's degrees of freedom is far too liberal at p ~ 1e-8 with T = 4).

    A low-M render is not Gaussian everywhere: a pixel can jump on a rare event (the sun
    hit by `brdf`, an occluder hit by 1 of M `resample` draws) that all K golden renders
    of that pixel missed. Two things keep such pixels from false alarms: the test's own
    renders enter s², so an event raises the difference and the variance together; and
    s_K² is `neighbourhood_variance`, which sees the events of the 8 neighbours. The
    price is a conservative test on Gaussian pixels (about a tenth of the nominal rate).

    Pixels are independent (each has its own random streams), so the family of
    N = H·W·3 tests is corrected by Bonferroni: one two-sided p < (α/2)/N fails the case at
    a family-wise false-alarm rate of at most α/2 (Holm's procedure rejects the same).

    A change spread thinly over the whole image need not flag any one pixel, so each
    channel's image sum is tested too: z = Σ(x̄_T − x̄_K) / √Σ(s_K²·(1/T + 1/K)) is normal
    by the central limit theorem over the pixels; |z| > z_{1 − α/12} fails (the other α/2,
    over three channels).

    Variances are floored at (STAT_VARIANCE_FLOOR_RTOL·|x̄_K| + STAT_VARIANCE_FLOOR_ATOL)²,
    so pixels that no seed changes (the background) are held to the tight tolerance
    instead of dividing by 0."""
    mt, mk = np.asarray(test.mean, np.float64), np.asarray(golden.mean, np.float64)
    dof = test.count + golden.count - 2
    pooled = ((test.count - 1) * np.asarray(test.var, np.float64)
              + (golden.count - 1) * neighbourhood_variance(golden.var)) / dof
    floor = (STAT_VARIANCE_FLOOR_RTOL * np.abs(mk) + STAT_VARIANCE_FLOOR_ATOL) ** 2
    scale = 1.0 / test.count + 1.0 / golden.count  # Var(x̄_T − x̄_K) = σ²·(1/T + 1/K)
    t = (mt - mk) / np.sqrt(np.maximum(pooled, floor) * scale)
    # The sum's variance from the golden renders alone: summed over thousands of pixels it
    # is precise, and unlike the test's own variance it does not shrink together with the
    # sum when the test renders miss the rare bright samples (which skews z).
    z = (mt - mk).sum(axis=(0, 1)) / np.sqrt((np.maximum(golden.var, floor) * scale).sum(axis=(0, 1)))
    return StatisticalTest(t, dof, float(stats.t.isf(alpha / 4.0 / t.size, dof)), z,
                           float(stats.norm.isf(alpha / 12.0)))


def compare_statistical(case: Case, test: Moments, golden: Moments,
                        alpha: float = STAT_ALPHA) -> Verdict:
    """`statistical_test` as a Verdict: the statistic is the larger of the pixel and the
    channel-sum ratios (|t| / t_crit, |z| / z_crit), so a value above 1 fails."""
    _check_shapes(case, np.asarray(test.mean), np.asarray(golden.mean))
    result = statistical_test(test, golden, alpha)
    abs_t = np.abs(result.t)
    flagged = (abs_t > result.t_critical).any(axis=-1)
    summary = (f"pixels: max |t| {abs_t.max():.2f} vs t_crit {result.t_critical:.2f} (T={test.count} vs "
               f"K={golden.count} renders, dof {result.dof}, {result.t.size} tests at family-wise "
               f"α {alpha / 2:g}; {int(flagged.sum())} pixels flagged, p_min {result.p_min:.1e}); "
               f"channel sums: z {', '.join(f'{z:+.2f}' for z in result.channel_z)} vs ±{result.z_critical:.2f}")
    return Verdict(case.name, "statistical", max(result.pixel_ratio, result.sum_ratio), 1.0, summary,
                   abs_t / result.t_critical)


def _check_shapes(case: Case, image: np.ndarray, golden: np.ndarray) -> None:
    if image.shape != golden.shape:
        raise FsglError(f"{case.name}: render is {image.shape}, golden {golden.shape}: "
                        "run python tools/update_goldens.py")


# -- failure report ------------------------------------------------------------------------------
def default_report_dir() -> Path:
    """$FSGL_REGRESSION_OUT, else out/regression/<timestamp>/ under the working folder."""
    if os.environ.get("FSGL_REGRESSION_OUT"):
        return Path(os.environ["FSGL_REGRESSION_OUT"])
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("out") / "regression" / stamp


@dataclass(frozen=True)
class ReportEntry:
    verdict: Verdict
    files: dict[str, str]   # label -> PNG path relative to the report folder


class FailureReport:
    """Writes each failing comparison's images under ``folder/<case>-<kind>/`` and keeps
    ``folder/index.html`` listing every failure so far, side by side.

    Per failure: render.exr, golden.exr, absdiff.exr (|x − g|), flip.exr (HDR-FLIP,
    fsgl.metrics.flip with the golden as reference) and score.exr (the comparison's score
    per pixel and channel, failing above 1) as data, and PNGs for the page: the
    renders at one exposure that puts the golden's 99th percentile at 1, the difference
    and FLIP in false colour, and the failing pixels. For a statistical failure "render"
    and "golden" are the means of the test's and the golden's renders. The folder is made
    at the first failure only, so a passing run leaves nothing behind."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.entries: list[ReportEntry] = []

    @property
    def index(self) -> Path:
        return self.folder / "index.html"

    def add(self, verdict: Verdict, image: np.ndarray, golden: np.ndarray) -> Path:
        """Write one failure's files and rewrite the page; returns the case's folder."""
        from fsgl.metrics import flip, flip_parameters  # flip-evaluator only when something fails

        name = f"{verdict.case}-{verdict.kind}"
        folder = self.folder / name
        folder.mkdir(parents=True, exist_ok=True)
        diff = np.abs(np.asarray(image, np.float32) - np.asarray(golden, np.float32))
        flip_map, flip_mean = flip(image, golden, flip_parameters(golden))
        for label, data in (("render", image), ("golden", golden), ("absdiff", diff),
                            ("flip", np.repeat(flip_map[..., None], 3, axis=2)), ("score", verdict.score)):
            write_image(folder / f"{label}.exr", data)
        exposure = _exposure(golden)
        write_image(folder / "render.png", image, exposure)
        write_image(folder / "golden.png", golden, exposure)
        diff_y = diff.mean(axis=-1)
        _false_colour(folder / "absdiff.png", diff_y, "inferno", 0.0, max(float(diff_y.max()), 1e-12))
        _false_colour(folder / "flip.png", flip_map, "magma", 0.0, 1.0)
        _false_colour(folder / "flagged.png", verdict.flagged.astype(np.float32), "gray", 0.0, 1.0)
        files = {label: f"{name}/{label}.png" for label in ("render", "golden", "absdiff", "flip", "flagged")}
        captions = {"absdiff": f"|render − golden| (max {diff_y.max():.3g})",
                    "flip": f"FLIP (mean {flip_mean:.4f})", "flagged": "failing pixels",
                    "render": f"render (exposure {exposure:+.2f})", "golden": "golden"}
        self.entries.append(ReportEntry(verdict, {captions[k]: v for k, v in files.items()}))
        self._write_index()
        return folder

    def _write_index(self) -> None:
        rows = []
        for entry in self.entries:
            cells = "".join(f'<figure><img src="{html.escape(src)}"><figcaption>{html.escape(label)}'
                            f"</figcaption></figure>" for label, src in entry.files.items())
            rows.append(f"<section><h2>{html.escape(entry.verdict.case)} — {entry.verdict.kind}</h2>"
                        f"<p>{html.escape(entry.verdict.summary)}</p><div>{cells}</div></section>")
        page = ("<!doctype html><meta charset='utf-8'><title>fsgl regression failures</title>"
                "<style>body{font-family:sans-serif;background:#222;color:#eee}"
                "div{display:flex;gap:8px;flex-wrap:wrap}figure{margin:0}"
                "img{width:256px;image-rendering:pixelated}figcaption{font-size:80%}</style>"
                f"<h1>{len(self.entries)} failing regression comparisons</h1>" + "".join(rows) + "\n")
        write_atomically(self.index, lambda tmp: tmp.write_text(page, encoding="utf-8"))


def _exposure(golden: np.ndarray) -> float:
    level = float(np.percentile(np.asarray(golden).mean(axis=-1), 99))
    return -math.log2(level) if level > 0 else 0.0


def _false_colour(path: Path, values: np.ndarray, cmap: str, vmin: float, vmax: float) -> None:
    from matplotlib import image as mpl_image  # the compare extras, only for reports

    write_atomically(path, lambda tmp: mpl_image.imsave(tmp, values, cmap=cmap, vmin=vmin, vmax=vmax,
                                                        format="png"))

