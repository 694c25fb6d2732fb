"""Image-diff regression tests against tests/golden/ (tests/regression.py), and their self-test.

Every sampler × visibility mode × map of the default scene at 64×48:

- `test_tight`: the GOLDEN_SEED render against its golden, per pixel within
  1e-4·|g| + 1e-6 in every channel, at most 3 pixels excepted. It guarantees that the same
  code renders the same image on any machine whose GLSL built-ins give the golden's bits
  (the fingerprint the manifest records: llvmpipe with fused multiply-adds, any x86-64
  CPU with AVX2 and FMA, any vector width); on another it is skipped, saying why;
- `test_statistical` (random samplers): 4 renders (the tight test's seed and 3 others) against the mean and
  variance of 32 golden renders, a two-sample t test per pixel and channel (Bonferroni)
  plus a z test of each channel's sum, at a false-alarm rate of 1e-3 per case;
- the self-test plants four real regressions and checks that the suite catches each
  where it changes the image (and flags nothing where it cannot).

A failure writes the render, the golden, |difference|, FLIP and the score under
out/regression/<timestamp>/ ($FSGL_REGRESSION_OUT), with index.html showing them all.
If a change is intended: python tools/update_goldens.py (see docs/guide/testing.md, "Regression tests").
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

import regression as rg
from fsgl.errors import FsglError
from fsgl.image_io import ImageReader
from fsgl.renderer import Renderer
from fsgl.sampling import GRID_SAMPLERS, SAMPLERS
from fsgl.scene import Scene

ROOT = Path(__file__).resolve().parent.parent
CASES = rg.cases()


def _manifest() -> dict:
    try:
        return rg.read_manifest()
    except FsglError:
        return {}  # test_manifest_matches_suite says so; the other tests fail on reading


MANIFEST = _manifest()
RANDOM_CASES = [c for c in CASES if MANIFEST.get("cases", {}).get(c.name, {}).get("random", True)]
# The planted regressions test the comparisons themselves, on the `exact` cases: the other
# modes' goldens are compared in the same way, and their shadow rays start elsewhere.
# The self-test plants its faults in the default scene's exact cases: the glossy scene's go
# through the same harness and would only repeat them.
PLANT_CASES = [c for c in CASES if c.visibility == "exact" and c.scene == "default"]


def _params(cases: list[rg.Case]) -> list:
    """One parameter per case; under pytest-xdist a case's tests run on one worker, so that
    the statistical test reuses the tight test's render (RendererPool.render), and so do the
    cases that differ only in their map: one lighting program serves them (a cold shader
    cache compiles it once, not on both workers at once)."""
    return [pytest.param(case, id=case.name, marks=pytest.mark.xdist_group(
        f"regression-{case.scene}-{case.visibility}-{case.sampler}")) for case in cases]


@pytest.fixture(scope="module")
def pool(gl_ctx) -> Iterator[rg.RendererPool]:
    renderers = rg.RendererPool(gl_ctx)
    yield renderers
    renderers.release()


@pytest.fixture(scope="session")
def builtins(gl_ctx) -> str:
    return rg.builtin_fingerprint(gl_ctx)


def require_golden_builtins(case: rg.Case, builtins: str) -> None:
    """Skip a same-seed comparison where the golden's built-ins gave other bits."""
    recorded = MANIFEST.get("cases", {}).get(case.name, {}).get("builtins")
    if recorded != builtins:
        pytest.skip(f"{case.name}: the golden was rendered where GLSL's built-ins give other bits "
                    f"(fingerprint {recorded}, here {builtins}), across which the tight rule does not hold "
                    "(tests/regression.py); the statistical test applies")


@pytest.fixture(scope="session")
def report() -> rg.FailureReport:
    return rg.FailureReport(rg.default_report_dir())


def expect_pass(verdict: rg.Verdict, image: np.ndarray, golden: np.ndarray, report: rg.FailureReport,
                case: rg.Case) -> None:
    """Fail with the verdict's numbers and where its images went."""
    if verdict.passed:
        return
    folder = report.add(verdict, image, golden)
    driver = MANIFEST.get("cases", {}).get(case.name, {}).get("driver", "?")
    pytest.fail(f"{verdict}\n  images: {folder.resolve()}\n  all failures: {report.index.resolve()}\n"
                f"  goldens rendered by {driver}; if the change is intended: python tools/update_goldens.py",
                pytrace=False)


def test_manifest_matches_suite() -> None:
    assert MANIFEST, f"no {rg.GOLDEN_DIR / rg.MANIFEST}: run python tools/update_goldens.py"
    assert rg.check_manifest(MANIFEST) == []
    unrecorded = [name for name, info in MANIFEST["cases"].items() if not info.get("builtins")]
    assert not unrecorded, f"no built-ins fingerprint for {unrecorded}: run python tools/update_goldens.py"


@pytest.mark.parametrize("case", _params(CASES))
def test_tight(case: rg.Case, pool: rg.RendererPool, report: rg.FailureReport, builtins: str) -> None:
    require_golden_builtins(case, builtins)
    golden = rg.read_golden(case)
    image = pool.render(case, rg.GOLDEN_SEED)
    expect_pass(rg.compare_tight(case, image, golden.image), image, golden.image, report, case)


@pytest.mark.parametrize("case", _params(RANDOM_CASES))
def test_statistical(case: rg.Case, pool: rg.RendererPool, report: rg.FailureReport) -> None:
    """Other seeds than the goldens': what must pass when only the random numbers change."""
    golden = rg.read_golden(case)
    assert golden.moments is not None, f"{case.name}: no mean/variance golden"
    test = pool.moments(case, rg.TEST_SEEDS)
    verdict = rg.compare_statistical(case, test, golden.moments)
    print(verdict)
    expect_pass(verdict, test.mean, golden.moments.mean, report, case)


# -- self-test: planted regressions --------------------------------------------------------------
def _brighter(scene: Scene) -> Scene:
    env = scene.environment
    return scene.with_overrides(environment=replace(env, scale=env.scale * 1.02))


def _rotate_one_texel(scene: Scene) -> Scene:
    env = scene.environment
    with ImageReader(env.path) as image:
        width = image.width
    return scene.with_overrides(environment=replace(env, rotation_deg=env.rotation_deg + 360.0 / width))


def _scene_shadow_offset(renderer: Renderer) -> None:
    """Every exact shadow ray 1e-4 of the scene's diagonal off its surface, as before
    December 2026 (fsgl/geometry.py); the G-buffer pass reads the offsets at each render."""
    geometry = renderer.geometry
    diagonal = float(np.linalg.norm(np.ptp(geometry.bounds, axis=0)))
    offsets = np.full(len(geometry.face_shadow_offsets), 1e-4 * diagonal, np.float32)
    renderer.gbuffer_pass.face_offsets.write(offsets.tobytes())


DROPPED_ROW = 8  # the middle row (i1) of the 16×64 grid: u1 ≈ 0.53, θ ≈ 47°


def _drop_grid_row(renderer: Renderer) -> None:
    renderer.lighting.extra_defines["FSGL_PLANT_DROP_GRID_ROW"] = DROPPED_ROW


TABLE_SAMPLERS = ("env", "mis", "reference", "fs-mis", "fs-product")  # they sample the map through its tables


def _names(maps: tuple[str, ...], samplers: tuple[str, ...]) -> frozenset[str]:
    return frozenset(rg.Case(s, m, "exact").name for m in maps for s in samplers)


ALL_SAMPLERS = tuple(SAMPLERS)
RANDOM_SAMPLERS = tuple(dict.fromkeys(case.sampler for case in RANDOM_CASES))


@dataclass(frozen=True)
class Expectation:
    """A planted regression, the cases whose tight test must fail (all others must pass:
    the fault does not reach them) and the random cases whose statistical test must fail
    (measured margins at least 2.8; elsewhere the change is below the noise of 4 renders)."""

    plant: rg.Plant
    tight: frozenset[str]
    statistical: frozenset[str]


EXPECTATIONS = [
    # 2 %: the background alone (no seed changes it) fails the statistical test 45-fold.
    Expectation(rg.Plant("brightness-2pct", change_scene=_brighter),
                _names(rg.MAPS, ALL_SAMPLERS), _names(rg.MAPS, RANDOM_SAMPLERS)),
    Expectation(rg.Plant("shadow-offset-of-the-scene", change_renderer=_scene_shadow_offset),
                _names(rg.MAPS, ALL_SAMPLERS), _names(("clear_sky",), ("resample", "dither", "reference"))),
    # The overcast map does not depend on azimuth: rotating it changes only what its
    # sampling tables pick.
    Expectation(rg.Plant("env-rotated-1-texel", change_scene=_rotate_one_texel),
                _names(("clear_sky",), ALL_SAMPLERS) | _names(("overcast",), TABLE_SAMPLERS),
                _names(("clear_sky",), ("resample", "dither", "reference"))),
    Expectation(rg.Plant("grid-row-dropped", change_renderer=_drop_grid_row),
                _names(rg.MAPS, GRID_SAMPLERS), _names(rg.MAPS, ("resample", "dither"))),
]


@pytest.mark.parametrize("expectation", EXPECTATIONS, ids=[e.plant.name for e in EXPECTATIONS])
def test_planted_regression_is_caught(expectation: Expectation, pool: rg.RendererPool, builtins: str) -> None:
    """Each planted fault fails the tight test wherever it reaches and the statistical
    test where it exceeds the noise; the margins (statistic / threshold) are printed."""
    wrong = []
    for case in PLANT_CASES:
        require_golden_builtins(case, builtins)
        golden = rg.read_golden(case)
        tight = rg.compare_tight(case, pool.render(case, rg.GOLDEN_SEED, expectation.plant), golden.image)
        line = f"{expectation.plant.name} {case.name}: tight {tight.statistic:.0f}/{tight.threshold:.0f} px"
        if tight.passed == (case.name in expectation.tight):
            wrong.append(f"{'missed' if tight.passed else 'flagged'} by tight: {tight}")
        if case.name in expectation.statistical:
            assert golden.moments is not None
            test = pool.moments(case, rg.TEST_SEEDS, expectation.plant)
            statistical = rg.compare_statistical(case, test, golden.moments)
            line += f", statistical margin {statistical.margin:.2f}"
            if statistical.passed:
                wrong.append(f"missed by statistical: {statistical}")
        print(line)
    assert not wrong, "\n".join(wrong)


def test_grid_row_plant_reaches_the_shader(pool: rg.RendererPool) -> None:
    """The hook itself: the define is part of the program cache key, and removing it
    restores the golden image bit for bit."""
    case = rg.Case("fs", "overcast")
    renderer = pool.get(case)
    clean = rg.render_case(renderer, case, rg.GOLDEN_SEED)
    renderer.lighting.extra_defines["FSGL_PLANT_DROP_GRID_ROW"] = DROPPED_ROW
    try:
        planted = rg.render_case(renderer, case, rg.GOLDEN_SEED)
    finally:
        renderer.lighting.extra_defines.clear()
    assert not np.array_equal(planted, clean)
    assert np.array_equal(rg.render_case(renderer, case, rg.GOLDEN_SEED), clean)


# -- self-test: the statistics and the report, without rendering ---------------------------------
def _gaussian(rng: np.random.Generator, count: int, sigma: float) -> rg.Moments:
    return rg.Moments.of(1.0 + sigma * rng.standard_normal((count, 8, 8, 3)))


def test_statistical_test_is_conservative_on_gaussian_pixels() -> None:
    """At α = 0.2 a Bonferroni family at α/2 would flag 9.5 % of images; the neighbourhood
    variance makes it fewer, but not none."""
    rng = np.random.default_rng(7)
    k, t = len(rg.STAT_SEEDS), len(rg.TEST_SEEDS)
    alarms = sum(rg.statistical_test(_gaussian(rng, t, 1e-3), _gaussian(rng, k, 1e-3), alpha=0.2).pixel_ratio > 1
                 for _ in range(2000))
    assert 0 < alarms < 2000 * 0.095


def test_statistical_test_flags_a_shift_and_tolerates_rare_events() -> None:
    rng = np.random.default_rng(8)
    k, t = len(rg.STAT_SEEDS), len(rg.TEST_SEEDS)
    golden = _gaussian(rng, k, 1e-3)
    shifted = 1.0 + 1e-3 * rng.standard_normal((t, 8, 8, 3))
    shifted[:, 3, 4, 1] += 0.01  # 10 standard deviations in one pixel and channel
    result = rg.statistical_test(rg.Moments.of(shifted), golden)
    assert np.argwhere(np.abs(result.t) > result.t_critical).tolist() == [[3, 4, 1]]
    # A pixel that jumps by J with probability q = 0.1 (an occluder hit): 3 of 4 test
    # renders jump, none of the 32 golden ones did, but its neighbour's did.
    quiet = _gaussian(rng, k, 1e-6)
    var = quiet.var.copy()
    var[2, 3] = 0.1 * 0.9 * 0.05 ** 2
    rare = 1.0 + 1e-6 * rng.standard_normal((t, 8, 8, 3))
    rare[:3, 2, 2] += 0.05
    assert rg.statistical_test(rg.Moments.of(rare), replace(quiet, var=var)).pixel_ratio < 1
    assert rg.statistical_test(rg.Moments.of(rare), quiet).pixel_ratio > 1  # why neighbours count


def test_tight_comparison_allows_a_few_outliers() -> None:
    case = rg.Case("fs", "overcast")
    golden = np.full((rg.HEIGHT, rg.WIDTH, 3), 0.5, np.float32)
    assert rg.compare_tight(case, golden * (1 + 5e-5), golden).passed  # within 1e-4 relative
    image = golden.copy()
    image.reshape(-1, 3)[:rg.TIGHT_MAX_OUTLIERS] *= 1.1
    assert rg.compare_tight(case, image, golden).passed
    image.reshape(-1, 3)[:rg.TIGHT_MAX_OUTLIERS + 1] *= 1.1
    verdict = rg.compare_tight(case, image, golden)
    assert not verdict.passed and verdict.statistic == rg.TIGHT_MAX_OUTLIERS + 1


def test_failure_report_writes_images_and_one_page(tmp_path: Path) -> None:
    report = rg.FailureReport(tmp_path / "report")
    for sampler in ("fs", "fs-serpentine"):
        case = rg.Case(sampler, "clear_sky")
        golden = rg.read_golden(case).image
        image = golden * np.float32(1.02)
        folder = report.add(rg.compare_tight(case, image, golden), image, golden)
    names = {p.name for p in folder.iterdir()}
    assert {f"{n}.exr" for n in ("render", "golden", "absdiff", "flip", "score")} <= names
    assert {f"{n}.png" for n in ("render", "golden", "absdiff", "flip", "flagged")} <= names
    page = report.index.read_text(encoding="utf-8")
    assert page.count("<section>") == 2 and f"{folder.name}/flip.png" in page


def test_update_goldens_refuses_in_ci(tmp_path: Path) -> None:
    env = {**os.environ, "CI": "true"}
    run = subprocess.run([sys.executable, str(ROOT / "tools" / "update_goldens.py"), "--golden-dir", str(tmp_path)],
                         env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "refusing" in run.stderr and "--force-in-ci" in run.stderr
    assert not any(tmp_path.iterdir())
