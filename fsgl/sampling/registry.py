"""The samplers: one record each, from which everything else that lists samplers derives.

A record names the sampler (the same in the API, the CLI, the docs and the GLSL) and
its numpy twin, the module fsgl/sampling/<module>.py; its GLSL twin is
glsl/sampling/<module>.glsl. Two kinds, one GLSL signature each:

- a *pixel* sampler's files define ``estimate``: numpy ``estimate(p: PixelPass)``, GLSL
  ``vec3 estimate(Surface s, uvec2 pixel)``;
- a *grid* sampler's files define ``select``: numpy ``select(importances, spp, rng,
  grid_ndim) -> SelectionBatch``, GLSL ``void select_cells(inout uint rng)``, which calls
  ``grid_take(cell, weight)`` for each chosen cell; the pixel estimator around it is
  shared by every grid sampler (fsgl/sampling/grid_estimator.py and its GLSL twin).

Adding a sampler: CONTRIBUTING.md. tests/test_registry.py checks that every record has
every part.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np

from fsgl.defaults import DEFAULT_SPP, REFERENCE_SPP
from fsgl.errors import FsglError
from fsgl.sampling import (brdf, dither, env, fs, fs_mis, fs_product, fs_serpentine, grid_estimator, mis,
                           reference, resample)
from fsgl.sampling.random import STREAM_DITHER, STREAM_RESAMPLE
from fsgl.sampling.shading import PixelPass


@dataclass(frozen=True)
class Sampler:
    """One sampler: its name, its numpy twin and the flags its GLSL and tests go by.

    Attributes:
        name: the name in the API, the CLI, the docs and the GLSL.
        summary: one line, for the docs' sampler table and ``--help``.
        twin: the numpy module, fsgl/sampling/<module>.py; glsl/sampling/<module>.glsl is its twin.
        uses_grid: chooses cells of the per-pixel importance grid.
        random: the image depends on the seed.
        stream: grid samplers: the random stream ``select`` draws from.
        at_most_once_per_cell: M may not exceed the grid's cells.
        progressive: renders M in passes of REFERENCE_PASS_SPP.
        default_spp: M when none is given.
        pixel_filter: the pixel filter when none is given (RenderSettings.pixel_filter):
            ``"box"`` for `reference`, every pixel's integral, as Mitsuba's and Cycles' are.
        scans_grid: a scan of its own over the grid's cells (fs-mis, fs-product): it reads
            the grid's resolution without choosing the grid's cells.
        compiles_spp: its GLSL sizes arrays by M, so M is compiled in (the define SPP), one
            program per M; the others read M from the uniform pass_spp
            (glsl/sampling/pass_spp.glsl), one program for every M.
    """

    name: str
    summary: str                        # one line: the docs' table, --help
    twin: ModuleType                    # fsgl/sampling/<module>.py, numpy
    uses_grid: bool                     # chooses cells of the per-pixel importance grid
    random: bool                        # the image depends on the seed
    stream: int | None = None           # grid samplers: the random stream ``select`` draws from
    at_most_once_per_cell: bool = False  # so M may not exceed the grid's cells
    progressive: bool = False           # renders M in passes of REFERENCE_PASS_SPP
    default_spp: int = DEFAULT_SPP      # M when none is given
    pixel_filter: str = "center"        # when none is given: "center" or "box"
    scans_grid: bool = False            # reads the grid's resolution for a scan of its own
    compiles_spp: bool = False          # M sizes arrays in its GLSL: a define, not a uniform

    @property
    def module(self) -> str:
        """The twin's module name, also the GLSL file's stem."""
        return self.twin.__name__.rsplit(".", 1)[1]

    @property
    def reads_grid(self) -> bool:
        """Its GLSL reads the grid's resolution (the defines GRID_R1, GRID_R2); the others'
        programs are the same for every grid."""
        return self.uses_grid or self.scans_grid

    @property
    def glsl(self) -> str:
        """Its GLSL file, relative to glsl/."""
        return f"sampling/{self.module}.glsl"

    def estimate(self, p: PixelPass) -> np.ndarray:
        """The numpy twin of what the lighting shader computes for pixel ``p``: (3,) float64."""
        if self.uses_grid:
            return grid_estimator.estimate(p, self.twin.select, self.stream)
        return self.twin.estimate(p)


SAMPLERS: dict[str, Sampler] = {s.name: s for s in [
    Sampler("brdf", "cosine-weighted hemisphere sampling, per-pixel random numbers",
            brdf, uses_grid=False, random=True),
    Sampler("resample", "importance resampling over the grid: M draws with replacement, probability ∝ I",
            resample, uses_grid=True, random=True, stream=STREAM_RESAMPLE),
    Sampler("dither", "random dithering: each grid point taken with probability min(1, I/I_T)",
            dither, uses_grid=True, random=True, stream=STREAM_DITHER, at_most_once_per_cell=True),
    Sampler("fs", "the paper's Floyd–Steinberg sampler, as its text says",
            fs, uses_grid=True, random=False, at_most_once_per_cell=True),
    Sampler("fs-serpentine", "the authors' GPU variant: serpentine scan, threshold I_T/2",
            fs_serpentine, uses_grid=True, random=False, at_most_once_per_cell=True),
    Sampler("env", "environment importance sampling over the whole map (pbrt-v4, Mitsuba 3)",
            env, uses_grid=False, random=True),
    Sampler("mis", "`env` and `brdf`, M/2 each, balance heuristic",
            mis, uses_grid=False, random=True),
    Sampler("reference", "converged ground truth, progressive (default M = 1024, passes of 64)",
            reference, uses_grid=False, random=True, progressive=True, default_spp=REFERENCE_SPP,
            pixel_filter="box"),
    # Its grid is its own (systematic samples, jittered, weighed with env's density), not
    # the shared grid estimator's: a pixel sampler in the registry's terms.
    Sampler("fs-mis", "Floyd–Steinberg along the serpentine of a coarse grid with a random start (unbiased) "
            "+ stratified env samples, balance heuristic", fs_mis, uses_grid=False, random=True,
            scans_grid=True, compiles_spp=True),
    Sampler("fs-product", "Floyd–Steinberg along the serpentine of the map's blocks weighted by L × a cosine bound "
            "tabulated per normal bin (unbiased, no MIS); the default", fs_product, uses_grid=False, random=True,
            scans_grid=True, compiles_spp=True),
]}
"""Every sampler by name, in the order of the docs' table and the viewer's digit keys
(1 `brdf` ... 0 `fs-product`)."""

GRID_SAMPLERS: tuple[str, ...] = tuple(name for name, s in SAMPLERS.items() if s.uses_grid)
RANDOM_SAMPLERS: frozenset[str] = frozenset(name for name, s in SAMPLERS.items() if s.random)


def get_sampler(name: str) -> Sampler:
    """The record of sampler ``name``; FsglError naming the choices for an unknown one."""
    try:
        return SAMPLERS[name]
    except KeyError:
        raise FsglError(f"unknown sampler {name!r}; choose one of {', '.join(SAMPLERS)}") from None


def readme_table() -> str:
    """The sampler table of docs/guide/samplers.md, made from the records (tests/test_registry.py
    keeps the page in step)."""
    rows = ["| name | what it is |", "|---|---|"]
    rows += [f"| `{s.name}` | {s.summary} |" for s in SAMPLERS.values()]
    return "\n".join(rows)
