"""Which lighting passes a render runs, at which sub-pixel positions, with how many samples.

Computed once per render from its checked settings (fsgl.settings.RenderSettings) and used
by the colour passes and by the AOVs, which read the G-buffers the colour passes rendered
(Renderer.render_with_aovs): the same positions for both, by construction.

- ``center`` without anti-aliasing: every pass at the pixel centre, one G-buffer.
- ``box``: pass k jittered to point k + 1 of Roberts' R2 sequence over the pixel, so that
  the passes together integrate the pixel's box (Mitsuba's `box`); a G-buffer per pass.
- ``center`` with aa = N > 1 (docs/conventions.md 4): the centre passes at position 0,
  then for each position 1..N-1 edge passes of ceil(M/N) samples that shade only the edge
  mask's pixels (fsgl.edges), averaged in by the box filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from fsgl.defaults import MAX_PASS_SPP, REFERENCE_PASS_SPP
from fsgl.settings import RenderSettings

_R2 = (0.7548776662466927, 0.5698402909980532)  # Roberts' R2 sequence
# pass_index of the edge passes (aa > 1) starts here: random streams (and the reference's
# sequence) of their own, apart from the centre passes' of any frame.
EDGE_PASS_BASE = 1 << 24

Jitter = tuple[float, float]


def r2_offset(k: int) -> Jitter:
    """Point k of Roberts' R2 sequence, centred: in [-1/2, 1/2)^2, (0, 0) at k = 0."""
    return ((0.5 + k * _R2[0]) % 1.0 - 0.5, (0.5 + k * _R2[1]) % 1.0 - 0.5)


def pass_jitter(pixel_filter: str, pass_index: int) -> Jitter:
    """Sub-pixel sample offset of a pass: 0 for `center` (docs/conventions.md 4); for `box`, a
    stratified R2 sequence over the pixel, so that the passes together integrate the
    pixel footprint as a box reconstruction filter does (Mitsuba's `box`)."""
    return (0.0, 0.0) if pixel_filter == "center" else r2_offset(pass_index + 1)


def aa_positions(aa: int, frame: int = 0) -> list[Jitter]:
    """Sub-pixel positions of frame ``frame`` under anti-aliasing: first the centre passes'
    position, R2 point ``frame`` (the centre in frame 0, so that frames move every pixel
    over its box), then the edge passes', R2 points frame·aa + 1 .. frame·aa + aa − 1.
    Frame 0 takes R2 points 0..aa−1."""
    return [r2_offset(frame)] + [r2_offset(frame * aa + k) for k in range(1, aa)]


def grid_shift(frame: int) -> Jitter:
    """Where frame ``frame`` puts the grid samplers' grid points inside their cells, in
    cell units from the centre: (0, 0) in frame 0 (docs/conventions.md 6), then the R2 sequence.

    A deterministic sampler (fs, fs-serpentine) renders the same image for the same grid,
    so an accumulation of frames (``fsgl view``) would never improve; with the grid
    points moving through their cells on a low-discrepancy sequence, the average over
    frames is a stratified estimate of the integral rather than of one grid quadrature,
    and approaches ``reference``. A point stays inside its own cell: u in [i/R, (i+1)/R).
    """
    return r2_offset(frame)


def pass_split(settings: RenderSettings) -> tuple[int, int]:
    """(M per pass, passes) of checked settings: a progressive sampler splits M into passes
    of REFERENCE_PASS_SPP; another random pixel sampler (its samples independent, so any
    split is unbiased) into as few equal passes as keep each within MAX_PASS_SPP; a grid
    sampler (its M is a quadrature of one grid, at most its cells) takes M in one pass."""
    total_spp, spec = settings.resolved_spp(), settings.spec
    if spec.progressive:
        pass_spp = min(total_spp, REFERENCE_PASS_SPP)
    elif spec.random and not spec.uses_grid:
        pass_spp = math.ceil(total_spp / math.ceil(total_spp / MAX_PASS_SPP))
    else:
        pass_spp = total_spp
    return pass_spp, math.ceil(total_spp / pass_spp)


MIN_FOOTPRINT_SCALE = 0.125  # pbrt-v4's floor: a lookup never filters less than 1/8 of the pixel


@dataclass(frozen=True)
class LightingPassPlan:
    """One lighting pass: its pass_index (random streams), sub-pixel position and M."""

    index: int
    jitter: Jitter
    spp: int


@dataclass(frozen=True)
class PassPlan:
    """The lighting passes of one render (module docstring).

    ``centre``: the passes every pixel gets, averaged. ``edges``: per anti-aliasing position
    1..aa-1, the passes that only edge pixels get (empty without anti-aliasing).
    ``edge_settings``: the settings the edge passes' programs are built for (M = ceil(M/aa)).
    """

    settings: RenderSettings
    centre: tuple[LightingPassPlan, ...]
    edges: tuple[tuple[LightingPassPlan, ...], ...]
    edge_settings: RenderSettings

    @staticmethod
    def of(settings: RenderSettings) -> "PassPlan":
        """The plan of checked ``settings``."""
        pass_spp, passes = pass_split(settings)
        edge_settings = replace(settings, spp=math.ceil(settings.resolved_spp() / settings.aa))
        frame = settings.frame
        indices = range(frame * passes, (frame + 1) * passes)
        if not (settings.aa > 1 and settings.pixel_filter == "center"):
            centre = tuple(LightingPassPlan(i, pass_jitter(settings.pixel_filter, i), pass_spp) for i in indices)
            return PassPlan(settings, centre, (), edge_settings)
        positions = aa_positions(settings.aa, frame)
        edge_spp, edge_passes = pass_split(edge_settings)
        centre = tuple(LightingPassPlan(i, positions[0], pass_spp) for i in indices)
        edges = tuple(tuple(LightingPassPlan(EDGE_PASS_BASE + (frame * settings.aa + k) * edge_passes + p,
                                             positions[k], edge_spp) for p in range(edge_passes))
                      for k in range(1, settings.aa))
        return PassPlan(settings, centre, edges, edge_settings)

    @property
    def anti_aliased(self) -> bool:
        return bool(self.edges)

    @property
    def footprint_scale(self) -> float:
        """The share of the pixel each G-buffer texture lookup filters (footprint.glsl):
        1/sqrt(K), at least 1/8, where every pixel is the mean of K positions (the box
        filter's passes), as pbrt-v4 scales its ray differentials; 1 for pixel centres and
        anti-aliasing, whose centre G-buffer also serves the interior pixels alone."""
        if self.anti_aliased or self.settings.pixel_filter != "box":
            return 1.0
        return max(MIN_FOOTPRINT_SCALE, 1.0 / math.sqrt(len(self.positions())))

    @property
    def total(self) -> int:
        """Lighting passes in all (what progress counts)."""
        return len(self.centre) + sum(len(passes) for passes in self.edges)

    def positions(self) -> list[Jitter]:
        """Each distinct sub-pixel position of the render once, in the order its G-buffers
        are rendered: the AOVs' sample points."""
        return list(dict.fromkeys([p.jitter for p in self.centre] + [passes[0].jitter for passes in self.edges]))
