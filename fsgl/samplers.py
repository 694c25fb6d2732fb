"""The sampler registry: one name per sampler, the same in the API, the CLI and the GLSL.

Each entry says which GLSL estimator the lighting pass runs (glsl/lighting/) and how
many visibility-tested samples per pixel (M, ``--spp``) it takes by default.
"""

from __future__ import annotations

from dataclasses import dataclass

from fsgl.errors import FsglError

DEFAULT_GRID = (16, 64)
# The default of `fsgl render` and the API: the lowest error at M = 32 on the default
# scene and map (clear sky with a sun), where the grid samplers are biased and brdf has
# fireflies (README, "Samplers compared"; on the smooth overcast map resample is best).
DEFAULT_SAMPLER = "mis"
DEFAULT_SPP = 32
REFERENCE_SPP = 1024      # reference's default M: converged enough for the checks of tests/
REFERENCE_PASS_SPP = 64   # reference renders progressively in passes of this many samples
# Each shading invocation holds about two float arrays of the grid's size; beyond this
# llvmpipe (Mesa 22.3) silently returns zeros for the fs samplers (measured at 16384).
MAX_GRID_CELLS = 8192
MAX_SPP = 2**31 - 1  # the shaders count samples (and M·R1·R2) in 32-bit ints
AT_MOST_ONCE_PER_CELL = ("dither", "fs", "fs-serpentine")  # see check_spp_for_grid


@dataclass(frozen=True)
class SamplerSpec:
    name: str
    estimate: str          # GLSL expression returning the pixel's radiance
    default_spp: int
    progressive: bool      # split M over several passes (with a progress bar)
    uses_grid: bool
    summary: str


SAMPLERS: dict[str, SamplerSpec] = {spec.name: spec for spec in [
    SamplerSpec("brdf", "estimate_brdf(s, pixel)", DEFAULT_SPP, False, False,
                "cosine-weighted hemisphere sampling, per-pixel random numbers"),
    SamplerSpec("resample", "estimate_resample(s, pixel)", DEFAULT_SPP, False, True,
                "importance resampling over the grid: M draws with replacement, probability ∝ I"),
    SamplerSpec("dither", "estimate_dither(s, pixel)", DEFAULT_SPP, False, True,
                "random dithering: each grid point taken with probability min(1, I/I_T)"),
    SamplerSpec("fs", "estimate_fs(s)", DEFAULT_SPP, False, True,
                "the paper's Floyd-Steinberg sampler: row-major scan, threshold I_T"),
    SamplerSpec("fs-serpentine", "estimate_fs_serpentine(s)", DEFAULT_SPP, False, True,
                "the authors' GPU variant: serpentine scan, threshold I_T/2"),
    SamplerSpec("env", "estimate_env(s, pixel)", DEFAULT_SPP, False, False,
                "environment importance sampling over the whole map, as pbrt-v4 and Mitsuba 3"),
    SamplerSpec("mis", "estimate_mis(s, pixel)", DEFAULT_SPP, False, False,
                "env and brdf, M/2 each, balance heuristic"),
    SamplerSpec("reference", "estimate_reference(s, pixel)", REFERENCE_SPP, True, False,
                "converged ground truth: environment + cosine sampling, balance heuristic, "
                "shifted R2 sequence, progressive"),
]}


def get_sampler(name: str) -> SamplerSpec:
    try:
        return SAMPLERS[name]
    except KeyError:
        raise FsglError(f"unknown sampler {name!r}; choose one of {', '.join(SAMPLERS)}") from None


def check_spp(spp: int) -> int:
    if isinstance(spp, bool) or not isinstance(spp, int) or not 1 <= spp <= MAX_SPP:
        raise FsglError(f"--spp must be a whole number from 1 to {MAX_SPP}, got {spp!r}")
    return spp


def check_grid(grid: tuple[int, int]) -> tuple[int, int]:
    if len(grid) != 2 or any(not isinstance(r, int) or r < 1 for r in grid) or grid[0] * grid[1] < 2:
        raise FsglError(f"--grid must be R1xR2 with at least 2 cells, got {grid!r}")
    if grid[0] * grid[1] > MAX_GRID_CELLS:
        raise FsglError(f"--grid {grid[0]}x{grid[1]} has {grid[0] * grid[1]} cells; "
                        f"at most {MAX_GRID_CELLS} are supported")
    return (int(grid[0]), int(grid[1]))


def check_spp_for_grid(spec: SamplerSpec, spp: int, grid: tuple[int, int]) -> None:
    """M against the grid of a grid sampler (samplers without a grid take any M).

    ``dither``, ``fs`` and ``fs-serpentine`` take each grid point at most once, so they
    cannot take more samples than the grid has cells: asking for more is an error rather
    than a render with fewer samples than asked. ``resample`` draws with replacement and
    takes any M up to the shaders' 32-bit limit on M·R1·R2.
    """
    if not spec.uses_grid:
        return
    cells = grid[0] * grid[1]
    if spec.name in AT_MOST_ONCE_PER_CELL and spp > cells:
        raise FsglError(f"--spp {spp} is more than the {cells} cells of the {grid[0]}x{grid[1]} grid, "
                        f"and {spec.name} takes each cell at most once; use --spp {cells} or less, "
                        f"or a larger --grid")
    if spp * cells > MAX_SPP:
        raise FsglError(f"--spp {spp} with a {grid[0]}x{grid[1]} grid: M·R1·R2 = {spp * cells} exceeds "
                        f"{MAX_SPP}, the shaders' integer range; use fewer samples or a smaller grid")
