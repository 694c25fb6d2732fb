"""What a render is asked for, checked: sampler, M, grid, seed, visibility mode, pixel
filter, anti-aliasing, frame and background -- everything that decides the image but the scene and
the camera.

`fsgl render`, `fsgl view`, `fsgl compare` and the API all check their options here,
before anything is loaded, with the defaults of fsgl/defaults.py.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from fsgl.defaults import DEFAULT_AA, DEFAULT_GRID, DEFAULT_SAMPLER, DEFAULT_SEED, DEFAULT_VISIBILITY, MAX_AA
from fsgl.errors import FsglError
from fsgl.sampling.registry import Sampler, get_sampler
from fsgl.visibility import check_visibility

# Each shading invocation holds about two float arrays of the grid's size; beyond this
# llvmpipe (Mesa 22.3) silently returns zeros for the fs samplers (measured at 16384).
MAX_GRID_CELLS = 8192
MAX_SPP = 2**31 - 1  # the shaders count samples (and M·R1·R2) in 32-bit ints
PIXEL_FILTERS = ("center", "box")
# What a pixel without an object shows: the environment, or nothing (RGBA, alpha = coverage,
# the colour premultiplied; objects marked `backdrop`, a model's ground, not drawn).
BACKGROUNDS = ("environment", "transparent")


def check_spp(spp: int) -> int:
    if isinstance(spp, bool) or not isinstance(spp, int) or not 1 <= spp <= MAX_SPP:
        raise FsglError(f"--spp must be a whole number from 1 to {MAX_SPP}, got {spp!r}")
    return spp


def check_aa(aa: int) -> int:
    """Sub-pixel positions of anti-aliasing (Renderer.render(aa=...)): a whole number 1..MAX_AA."""
    if isinstance(aa, bool) or not isinstance(aa, int) or not 1 <= aa <= MAX_AA:
        raise FsglError(f"--aa must be a whole number from 1 to {MAX_AA}, got {aa!r}")
    return aa


def check_pixel_filter(pixel_filter: str) -> str:
    if pixel_filter not in PIXEL_FILTERS:
        raise FsglError(f"unknown pixel filter {pixel_filter!r}; choose {' or '.join(PIXEL_FILTERS)}")
    return pixel_filter


def check_background(background: str) -> str:
    if background not in BACKGROUNDS:
        raise FsglError(f"unknown background {background!r}; choose {' or '.join(BACKGROUNDS)}")
    return background


def check_frame(frame: int) -> int:
    if isinstance(frame, bool) or not isinstance(frame, int) or frame < 0:
        raise FsglError(f"frame must be a whole number >= 0, got {frame!r}")
    return frame


def check_grid(grid: tuple[int, int]) -> tuple[int, int]:
    if len(grid) != 2 or any(not isinstance(r, int) or r < 1 for r in grid) or grid[0] * grid[1] < 2:
        raise FsglError(f"--grid must be R1xR2 with at least 2 cells, got {grid!r}")
    if grid[0] * grid[1] > MAX_GRID_CELLS:
        raise FsglError(f"--grid {grid[0]}x{grid[1]} has {grid[0] * grid[1]} cells; "
                        f"at most {MAX_GRID_CELLS} are supported")
    return (int(grid[0]), int(grid[1]))


def check_spp_for_grid(sampler: Sampler, spp: int, grid: tuple[int, int]) -> None:
    """M against the grid of a grid sampler (samplers without a grid take any M).

    A sampler that takes each grid point at most once (``dither``, ``fs``,
    ``fs-serpentine``) cannot take more samples than the grid has cells: asking for more
    is an error rather than a render with fewer samples than asked. ``resample`` draws
    with replacement and takes any M up to the shaders' 32-bit limit on M·R1·R2.
    """
    if not sampler.uses_grid:
        return
    cells = grid[0] * grid[1]
    if sampler.at_most_once_per_cell and spp > cells:
        raise FsglError(f"--spp {spp} is more than the {cells} cells of the {grid[0]}x{grid[1]} grid, "
                        f"and {sampler.name} takes each cell at most once; use --spp {cells} or less, "
                        f"or a larger --grid")
    if spp * cells > MAX_SPP:
        raise FsglError(f"--spp {spp} with a {grid[0]}x{grid[1]} grid: M·R1·R2 = {spp * cells} exceeds "
                        f"{MAX_SPP}, the shaders' integer range; use fewer samples or a smaller grid")


@dataclass(frozen=True)
class RenderSettings:
    """A render's settings (Renderer.render): the same settings, scene and camera give the
    same image, bit for bit.

    Attributes:
        sampler: a registered sampler's name (fsgl.sampling.registry.SAMPLERS).
        spp: M, the visibility-tested samples per pixel; None: the sampler's default
            (32; `reference` 1024, rendered in passes of 64).
        grid: the importance grid, (rows, columns), of the grid samplers.
        seed: the random numbers' seed.
        visibility: the shadow test: ``"exact"``, ``"voxel"`` or ``"cube"``.
        pixel_filter: ``"center"`` (pixel centres; ``aa`` box-filters edge pixels) or
            ``"box"`` (each pass jittered over the pixel: every pixel's integral; ``aa`` adds
            nothing); None: the sampler's (``"box"`` for `reference`, else ``"center"``).
        aa: sub-pixel positions of anti-aliased edge pixels (docs/conventions.md 4); 1 turns it off.
        frame: the index of this render among frames to be averaged (``fsgl view``); 0 is
            the plain render.
        background: ``"environment"`` (RGB, the sky where no object is) or ``"transparent"``
            (RGBA: premultiplied colour, alpha the covered fraction of the pixel's positions;
            neither the sky nor the objects marked ``backdrop`` are drawn, and backdrops
            still cast their shadows).
    """

    sampler: str = DEFAULT_SAMPLER
    spp: int | None = None             # M; None: the sampler's default
    grid: tuple[int, int] = DEFAULT_GRID
    seed: int = DEFAULT_SEED
    visibility: str = DEFAULT_VISIBILITY
    pixel_filter: str | None = None    # None: the sampler's (box for reference)
    aa: int = DEFAULT_AA
    frame: int = 0
    background: str = BACKGROUNDS[0]

    @property
    def spec(self) -> Sampler:
        return get_sampler(self.sampler)

    def resolved_spp(self) -> int:
        return check_spp(self.spp if self.spp is not None else self.spec.default_spp)

    def checked(self) -> "RenderSettings":
        """These settings with M resolved, every option checked (one-line FsglErrors)."""
        pixel_filter = check_pixel_filter(self.spec.pixel_filter if self.pixel_filter is None else self.pixel_filter)
        frame, aa = check_frame(self.frame), check_aa(self.aa)
        check_background(self.background)
        grid = check_grid(tuple(self.grid))
        spp = self.resolved_spp()
        check_spp_for_grid(self.spec, spp, grid)
        return replace(self, spp=spp, grid=grid, visibility=check_visibility(self.visibility),
                       pixel_filter=pixel_filter, aa=aa, frame=frame)
