"""Punctual lights: directional, point and spot lights, as glTF's KHR_lights_punctual defines them.

A light adds to the environment's light (docs/conventions.md 6): at a surface point x it
gives, from one direction ωl, the irradiance E(x) on a plane facing it, and the pixel gets
f(ωo, ωl) · max(0, n·ωl) · E(x) · v(x, ωl) -- no sampling, no noise; v is the visibility
mode's shadow ray towards the light (to the light's distance for a point or spot light).

    Light("directional", intensity=3.0, direction=(-1, -2, -1))            # a sun: E = 3
    Light("point", intensity=20.0, position=(0, 2, 0), color=(1, 0.8, 0.6))  # E = 20 / d²
    Light("spot", intensity=50.0, position=(0, 3, 0), direction=(0, -1, 0),
          inner_cone_deg=15, outer_cone_deg=25)

Units: glTF's photometric ones read as fsgl's radiometric ones, 1 lx = 1 unit of
irradiance and 1 cd = 1 unit of intensity (no 683 lm/W), in the units of the environment's
radiance; Mitsuba 3's `directional` (irradiance), `point` and `spot` (intensity) take the
same numbers. E is ``color × intensity`` times:

- directional: 1;
- point: 1/d², times glTF's range window clamp(1 − (d/range)⁴, 0, 1) where a range is given;
- spot: the point light's, times glTF's cone falloff s², s = clamp((cos θ − cos θo) /
  (cos θi − cos θo), 0, 1), θ the angle from the spot's axis, θi and θo its cones.

``irradiance`` is the numpy twin of glsl/lighting/punctual.glsl.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fsgl.errors import FsglError

LIGHT_KINDS = ("directional", "point", "spot")
DEFAULT_OUTER_CONE_DEG = 45.0  # glTF's π/4
# The GPU's record of a light (glsl/lighting/punctual.glsl): LIGHT_RECORD vec4s.
LIGHT_RECORD = 4
MIN_CONE_GAP = 1e-3  # cos θi − cos θo below this is a hard edge (glTF's own floor)

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Light:
    """A punctual light (module docstring: what it gives and in which units).

    Attributes:
        kind: "directional", "point" or "spot".
        color: linear RGB, >= 0; multiplies ``intensity``.
        intensity: lux (directional: the irradiance) or candela (point, spot: the
            intensity), >= 0.
        position: where a point or spot light is, world space.
        direction: where a directional or spot light shines (need not be unit length).
        range: a point or spot light's reach (glTF's smooth window), > 0; None: unlimited.
        inner_cone_deg: a spot's full-intensity cone, half-angle, 0 <= inner <= outer (equal:
            a hard edge, as Blender's glTF export writes a spot without blend).
        outer_cone_deg: the half-angle outside which a spot gives nothing, at most 90.
        name: for messages and the saved scene.
    """

    kind: str
    intensity: float = 1.0
    color: Vec3 = (1.0, 1.0, 1.0)
    position: Vec3 = (0.0, 0.0, 0.0)
    direction: Vec3 = (0.0, -1.0, 0.0)
    range: float | None = None
    inner_cone_deg: float = 0.0
    outer_cone_deg: float = DEFAULT_OUTER_CONE_DEG
    name: str = "light"

    def __post_init__(self) -> None:
        what = f"light {self.name!r}"
        if self.kind not in LIGHT_KINDS:
            raise FsglError(f"{what}: unknown kind {self.kind!r} (known: {', '.join(LIGHT_KINDS)})")
        if not (math.isfinite(self.intensity) and self.intensity >= 0.0):
            raise FsglError(f"{what}: intensity must be finite and >= 0, got {self.intensity}")
        for name in ("color", "position", "direction"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (3,) or not np.isfinite(value).all():
                raise FsglError(f"{what}: {name} must be three finite numbers, got {getattr(self, name)!r}")
        if (np.asarray(self.color) < 0).any():
            raise FsglError(f"{what}: color must be >= 0, got {self.color!r}")
        if np.linalg.norm(self.direction) < 1e-12:
            raise FsglError(f"{what}: direction is zero: give where the light shines")
        if self.range is not None and not (math.isfinite(self.range) and self.range > 0.0):
            raise FsglError(f"{what}: range must be a finite number > 0 (or left out: unlimited), got {self.range}")
        if not (0.0 <= self.inner_cone_deg <= self.outer_cone_deg <= 90.0 and self.outer_cone_deg > 0.0):
            raise FsglError(f"{what}: the cones must satisfy 0 <= inner_cone_deg <= outer_cone_deg <= 90, "
                            f"got {self.inner_cone_deg} and {self.outer_cone_deg}")

    @property
    def unit_direction(self) -> np.ndarray:
        d = np.asarray(self.direction, dtype=np.float64)
        return d / np.linalg.norm(d)

    @property
    def radiant(self) -> np.ndarray:
        """color × intensity: the irradiance (directional) or intensity (point, spot), RGB."""
        return np.asarray(self.color, dtype=np.float64) * self.intensity

    def cone(self) -> tuple[float, float]:
        """glTF's spot falloff as (scale, offset): s = clamp(cos θ · scale + offset, 0, 1)."""
        cos_inner, cos_outer = math.cos(math.radians(self.inner_cone_deg)), math.cos(math.radians(self.outer_cone_deg))
        scale = 1.0 / max(MIN_CONE_GAP, cos_inner - cos_outer)
        return scale, -cos_outer * scale

    def record(self) -> np.ndarray:
        """The light for glsl/lighting/punctual.glsl: (LIGHT_RECORD, 4) float32, rows
        [position, kind], [unit direction, range (0: unlimited)], [color × intensity, 0],
        [cone scale, cone offset, 0, 0]."""
        scale, offset = self.cone() if self.kind == "spot" else (0.0, 1.0)
        return np.array([[*self.position, LIGHT_KINDS.index(self.kind)],
                         [*self.unit_direction, self.range or 0.0],
                         [*self.radiant, 0.0],
                         [scale, offset, 0.0, 0.0]], dtype=np.float32)


def light_records(lights: tuple[Light, ...]) -> bytes:
    """Every light's record, one after the other (a storage buffer's contents)."""
    return np.concatenate([light.record() for light in lights]).tobytes() if lights else b""


def irradiance(light: Light, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At world ``points`` (..., 3): the unit direction to the light, its distance (inf for
    a directional light) and E, the irradiance on a plane facing it (RGB), unoccluded."""
    p = np.asarray(points, dtype=np.float64)
    if light.kind == "directional":
        to_light = np.broadcast_to(-light.unit_direction, p.shape)
        distance = np.full(p.shape[:-1], np.inf)
        falloff = np.ones(p.shape[:-1])
    else:
        offset = np.asarray(light.position, dtype=np.float64) - p
        distance = np.linalg.norm(offset, axis=-1)
        to_light = offset / np.maximum(distance, 1e-30)[..., None]
        falloff = 1.0 / np.maximum(distance, 1e-30) ** 2
        if light.range is not None:
            falloff *= np.clip(1.0 - (distance / light.range) ** 4, 0.0, 1.0)
        if light.kind == "spot":
            scale, offset_ = light.cone()
            cos_axis = -(to_light @ light.unit_direction)
            falloff *= np.clip(cos_axis * scale + offset_, 0.0, 1.0) ** 2
    return to_light, distance, falloff[..., None] * light.radiant
