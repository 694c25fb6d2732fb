"""The viewer's state without a window: settings changed by keys, the orbit camera, and
the accumulation of frames. Everything here is plain Python and numpy (tested without
a display); fsgl.viewer.app feeds it glfw's events.

Accumulation: while nothing that changes the image changes, frame k (k = 0, 1, ...) is
``Renderer.render(..., frame=k)`` and the image shown is the mean of frames 0..N-1. Frame
k continues the random streams of frames 0..k-1 and moves the grid samplers' grid points
inside their cells by ``fsgl.pass_plan.grid_shift(k)`` (Roberts' R2 sequence, frame 0 the
plain grid), so deterministic samplers (fs, fs-serpentine) add information every frame
and the mean converges to ``reference``. Any change of sampler, visibility, M, grid,
seed, camera or render size restarts at frame 0; exposure, the divider, the overlays do
not (they change only how the image is drawn).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from fsgl.errors import FsglError
from fsgl.sampling import SAMPLERS
from fsgl.scene import Camera
from fsgl.settings import check_grid, check_spp
from fsgl.visibility import MODES as VISIBILITY_MODES

MIN_POLAR_DEG = 1.0     # the orbit stops this far from straight above / below the target
MIN_DISTANCE = 1e-3     # of the home camera's distance to its target
ZOOM_PER_STEP = 0.9     # distance factor per wheel step toward the target


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: ``v`` rotated by ``angle`` (radians, right-handed) about unit ``axis``."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * np.dot(axis, v) * (1.0 - c)


class OrbitCamera:
    """Orbit, pan and zoom about a target, starting from (and reset to) ``home``.

    The orbit turns the eye about the target: about the home camera's ``up`` (yaw) and
    about the camera's right axis (pitch), the polar angle from ``up`` kept within
    [MIN_POLAR_DEG, 180 - MIN_POLAR_DEG] so the view never becomes parallel to ``up``.
    Mouse deltas are in window pixels; the scene follows the mouse ("grab" the scene):

    - orbit(dx, dy): dragging right turns the eye to its left about the target, dragging
      down raises it; half the window height of drag is 90 degrees.
    - pan(dx, dy): target and eye move together so that the point at the target's depth
      under the cursor stays under the cursor.
    - zoom(steps): the eye moves toward the target by ZOOM_PER_STEP per positive step.

    Untouched (or reset), ``camera()`` is exactly ``home`` at the asked size.
    """

    def __init__(self, home: Camera) -> None:
        self.home = home
        self.home_distance = float(np.linalg.norm(np.subtract(home.eye, home.target)))  # the orbit's at home
        self.reset()

    def reset(self) -> None:
        self.target = np.asarray(self.home.target, np.float64).copy()
        self.offset = np.subtract(self.home.eye, self.home.target).astype(np.float64)
        self.touched = False

    @property
    def up(self) -> np.ndarray:
        return _unit(np.asarray(self.home.up, np.float64))

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.offset))

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit (right, up, forward) of the current view (Camera.basis; the size is irrelevant)."""
        return self.camera(1, 1).basis()

    def orbit(self, dx: float, dy: float, window_height: int) -> None:
        if dx == 0 and dy == 0:
            return
        per_pixel = math.pi / max(1, window_height)
        up = self.up
        offset = _rotate(self.offset, up, -dx * per_pixel)
        # Pitch: set the polar angle from `up` directly, clamped, keeping the azimuth.
        r = float(np.linalg.norm(offset))
        polar = math.acos(float(np.clip(np.dot(offset / r, up), -1.0, 1.0)))
        lo = math.radians(MIN_POLAR_DEG)
        polar = min(max(polar - dy * per_pixel, lo), math.pi - lo)
        horizontal = offset - np.dot(offset, up) * up
        if np.linalg.norm(horizontal) < 1e-12 * r:  # home looked straight along `up`
            horizontal = np.cross(up, self.basis()[0])
        self.offset = r * (math.cos(polar) * up + math.sin(polar) * _unit(horizontal))
        self.touched = True

    def pan(self, dx: float, dy: float, window_height: int) -> None:
        if dx == 0 and dy == 0:
            return
        right, view_up, _ = self.basis()
        per_pixel = self.view_height() / max(1, window_height)
        self.target = self.target + (-dx * right + dy * view_up) * per_pixel
        self.touched = True

    def zoom(self, steps: float) -> None:
        if steps == 0:
            return
        distance = max(self.distance * ZOOM_PER_STEP ** steps, MIN_DISTANCE * self.home_distance)
        self.offset = _unit(self.offset) * distance
        self.touched = True

    def view_height(self) -> float:
        """The height the view spans at the target, world units: an orthographic camera's
        grows and shrinks with the orbit's distance, so that zooming zooms it too."""
        if self.home.orthographic:
            return self.home.ortho_height * self.distance / self.home_distance
        return 2.0 * self.distance * math.tan(math.radians(self.home.fov_y) / 2.0)

    def camera(self, width: int, height: int) -> Camera:
        if not self.touched:
            return replace(self.home, width=width, height=height)
        return replace(self.home, eye=tuple(float(x) for x in self.target + self.offset),
                       target=tuple(float(x) for x in self.target), width=width, height=height,
                       ortho_height=self.view_height() if self.home.orthographic else self.home.ortho_height)


@dataclass(frozen=True)
class RenderKey:
    """Everything that decides the rendered images; a different key restarts."""

    samplers: tuple[str, ...]
    visibility: str
    spp: int
    grid: tuple[int, int]
    seed: int
    camera: Camera


@dataclass
class ViewerState:
    """Settings the keys change. Methods named in fsgl.viewer.keys.BINDINGS return None or
    a short notice (a refused change, shown in the overlay)."""

    camera: OrbitCamera
    sampler: str = "fs"
    split_sampler: str = "brdf"
    split: bool = False
    divider: float = 0.5            # of the window width
    visibility: str = "exact"
    spp: int = 32
    grid: tuple[int, int] = (16, 64)
    seed: int = 0
    exposure: float = 0.0
    show_help: bool = False
    show_overlay: bool = True

    def samplers(self) -> tuple[str, ...]:
        """The samplers drawn: one, or (left, right) in split view (one if they are equal)."""
        if self.split and self.split_sampler != self.sampler:
            return (self.sampler, self.split_sampler)
        return (self.sampler,)

    def render_key(self, width: int, height: int) -> RenderKey:
        return RenderKey(self.samplers(), self.visibility, self.spp, self.grid, self.seed,
                         self.camera.camera(width, height))

    def apply(self, action: str, argument: Any = None) -> str | None:
        return getattr(self, action)(argument) if argument is not None else getattr(self, action)()

    # -- key actions ------------------------------------------------------------------
    def set_sampler(self, name: str) -> None:
        self.sampler = _known_sampler(name)

    def set_split_sampler(self, name: str) -> None:
        self.split_sampler = _known_sampler(name)

    def toggle_split(self) -> None:
        self.split = not self.split

    def move_divider(self, step: float) -> None:
        self.set_divider(self.divider + step)

    def set_divider(self, fraction: float) -> None:
        self.divider = float(min(max(fraction, 0.0), 1.0))

    def cycle_visibility(self) -> None:
        modes = list(VISIBILITY_MODES)
        self.visibility = modes[(modes.index(self.visibility) + 1) % len(modes)]

    def change_exposure(self, stops: float) -> None:
        self.exposure = round(self.exposure + stops, 6)

    def scale_spp(self, factor: int) -> str | None:
        spp = self.spp * factor if factor > 0 else max(1, self.spp // -factor)
        if spp == self.spp:
            return f"M is already {spp}"
        return self._set_checked("spp", spp, check_spp)

    def scale_grid(self, factor: int) -> str | None:
        if factor > 0:
            grid = (self.grid[0] * factor, self.grid[1] * factor)
        else:
            grid = (max(1, self.grid[0] // -factor), max(1, self.grid[1] // -factor))
        if grid == self.grid:
            return f"the grid is already {grid[0]}x{grid[1]}"
        return self._set_checked("grid", grid, check_grid)

    def _set_checked(self, name: str, value: Any, check: Callable[[Any], Any]) -> str | None:
        """Set ``name`` to ``check(value)``; the check's message if it refuses (nothing set)."""
        try:
            setattr(self, name, check(value))
        except FsglError as exc:
            return str(exc)
        return None

    def reset_camera(self) -> None:
        self.camera.reset()

    def toggle_help(self) -> None:
        self.show_help = not self.show_help

    def toggle_overlay(self) -> None:
        self.show_overlay = not self.show_overlay


def _known_sampler(name: str) -> str:
    if name not in SAMPLERS:
        raise FsglError(f"unknown sampler {name!r}; choose one of {', '.join(SAMPLERS)}")
    return name


@dataclass
class Accumulation:
    """The running mean of frames 0..N-1 per sampler, for one RenderKey."""

    key: RenderKey | None = None
    frames: int = 0
    sums: dict[str, np.ndarray] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)   # last frame's render time

    def restart(self, key: RenderKey) -> None:
        self.key, self.frames, self.sums, self.seconds = key, 0, {}, {}

    def add(self, images: dict[str, np.ndarray], seconds: dict[str, float]) -> None:
        """Add frame ``self.frames`` (one image per sampler of the key)."""
        assert self.key is not None and set(images) == set(self.key.samplers)
        for name, image in images.items():
            if name in self.sums:
                self.sums[name] += image
            else:
                self.sums[name] = image.astype(np.float64)
        self.seconds = dict(seconds)
        self.frames += 1

    def mean(self, sampler: str) -> np.ndarray:
        """(H, W, 3) float32: the mean of the frames so far (float64 sums)."""
        return (self.sums[sampler] / self.frames).astype(np.float32)
