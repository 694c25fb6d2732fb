"""Camera sets of a data set: orbits, Fibonacci spheres, random views, lists, a glTF's cameras.

Every set stands on a Framing: the point the cameras look at, how far they stand by default
and, for a model, the box they must stay out of. A model's framing is its bounding sphere
(centre: its box's centre; radius: the farthest vertex from there) seen so that the sphere
fits the image with the framing rule's margin (fsgl.scene.FRAMING_MARGIN) from every side;
a scene file's is its own camera (its target, its distance). Directions are (azimuth,
elevation) as the framing rule's: azimuth from the front (+Z) towards +X, elevation above
the horizon, both in degrees, seen from the centre. Every set is deterministic given its
table, and each camera gets an id: the set's name and its index (``orbit-007``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from fsgl.errors import FsglError
from fsgl.scene import FRAMING_FOV_Y, FRAMING_MARGIN, Camera, Scene, SceneObject

Vec3 = tuple[float, float, float]
GOLDEN_ANGLE_DEG = 180.0 * (3.0 - math.sqrt(5.0))  # 137.5...: Fibonacci spirals' turn per point
MAX_CAMERAS = 100_000


@dataclass(frozen=True)
class Framing:
    """Where a data set's cameras look and stand.

    Attributes:
        centre: the point every set's cameras look at (a list's views give their own).
        radius: the model's bounding sphere about ``centre``; 0 for a scene file.
        distance: the default eye distance from ``centre`` at ``fov_y`` for a width x height image.
        box: the model's world box (lo, hi) that no eye may be inside; None for a scene file.
    """

    centre: Vec3
    radius: float
    distance: float
    width: int
    height: int
    fov_y: float = FRAMING_FOV_Y
    box: tuple[Vec3, Vec3] | None = None

    @staticmethod
    def of_model(objects: Sequence[SceneObject], width: int, height: int, fov_y: float = FRAMING_FOV_Y) -> "Framing":
        """The framing of the model made of ``objects`` (world space, the ground left out)."""
        vertices = np.concatenate([obj.world_mesh().vertices for obj in objects]).astype(np.float64)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        centre = (lo + hi) / 2.0
        radius = max(float(np.linalg.norm(vertices - centre, axis=1).max()), 1e-9)
        return Framing(_vec(centre), radius, fit_distance(radius, fov_y, width, height), width, height, fov_y,
                       (_vec(lo), _vec(hi)))

    @staticmethod
    def of_scene(scene: Scene, width: int, height: int) -> "Framing":
        """The framing of a scene file: its camera's target and distance, no box."""
        camera = scene.camera
        distance = float(np.linalg.norm(np.subtract(camera.eye, camera.target)))
        return Framing(_vec(camera.target), 0.0, distance, width, height, camera.fov_y)

    def camera(self, azimuth_deg: float, elevation_deg: float, distance: float, where: str) -> Camera:
        """The camera at (azimuth, elevation, distance) from the centre, looking at it."""
        if not -90.0 <= elevation_deg <= 90.0:
            raise FsglError(f"{where}: elevation {elevation_deg:g} is outside -90 to 90 degrees")
        a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
        to_eye = np.array([math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e)])
        # Image up: the direction of rising elevation, world +Y's side of the view; it is
        # defined straight above and below too, where +Y is along the view.
        up = np.array([-math.sin(a) * math.sin(e), math.cos(e), -math.cos(a) * math.sin(e)])
        eye = np.asarray(self.centre) + distance * to_eye
        return self.checked(Camera(_vec(eye), self.centre, _vec(up), self.fov_y, self.width, self.height), where)

    def checked(self, camera: Camera, where: str) -> Camera:
        """``camera`` if its eye is outside the model's box, else a one-line FsglError."""
        if self.box is not None:
            lo, hi = np.asarray(self.box[0]), np.asarray(self.box[1])
            if np.all(np.asarray(camera.eye) > lo) and np.all(np.asarray(camera.eye) < hi):
                raise FsglError(f"{where}: the camera at {[round(v, 4) for v in camera.eye]} is inside the "
                                f"model's box {[round(v, 4) for v in lo]} to {[round(v, 4) for v in hi]}")
        return camera


def fit_distance(radius: float, fov_y: float, width: int, height: int) -> float:
    """The eye distance at which a sphere of ``radius`` fills the image up to the framing
    margin on its tighter side: sin(half-angle) = radius / distance."""
    tan_half = math.tan(math.radians(fov_y) / 2.0) * (1.0 - 2.0 * FRAMING_MARGIN) * min(1.0, width / height)
    return radius / math.sin(math.atan(tan_half))


# -- the sets -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class DatasetCamera:
    id: str
    camera: Camera


class SetTable:
    """One [[dataset.cameras]] table, read key by key; ``done`` refuses the keys never read."""

    def __init__(self, table: dict[str, Any], where: str) -> None:
        self.table, self.where, self.read = table, where, {"kind", "name"}

    def get(self, key: str, default: Any) -> Any:
        self.read.add(key)
        return self.table.get(key, default)

    def number(self, key: str, default: float) -> float:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise FsglError(f"{self.where}: {key}: expected a finite number, got {value!r}")
        return float(value)

    def count(self, key: str = "count") -> int:
        if key not in self.table:
            raise FsglError(f"{self.where}: needs {key} = N")
        value = self.get(key, None)
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_CAMERAS:
            raise FsglError(f"{self.where}: {key}: expected a whole number from 1 to {MAX_CAMERAS}, got {value!r}")
        return value

    def numbers(self, key: str, default: Sequence[float], length: int | None = None) -> list[float]:
        value = self.get(key, list(default))
        values = value if isinstance(value, list) else [value]
        if not values or (length is not None and len(values) != length) or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in values):
            shape = "[low, high]" if length == 2 else "a number or a list of numbers"
            raise FsglError(f"{self.where}: {key}: expected {shape}, got {value!r}")
        if length == 2 and values[0] > values[1]:
            raise FsglError(f"{self.where}: {key}: the low end {values[0]:g} is above the high end {values[1]:g}")
        return [float(v) for v in values]

    def distance(self, framing: Framing, scale: float) -> float:
        """The eye distance ``scale`` x the framing's; an eye inside the model's sphere is refused."""
        if scale <= 0:
            raise FsglError(f"{self.where}: distance_scale must be above 0, got {scale:g}")
        distance = scale * framing.distance
        if framing.box is not None and distance <= framing.radius:
            raise FsglError(f"{self.where}: distance_scale {scale:g} puts the cameras inside the model "
                            f"(distance {distance:.4g}, the model's radius {framing.radius:.4g})")
        return distance

    def done(self) -> None:
        unknown = sorted(set(self.table) - self.read)
        if unknown:
            raise FsglError(f"{self.where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(self.read))})")


def orbit(table: SetTable, framing: Framing) -> list[Camera]:
    """``count`` cameras evenly spaced in azimuth from ``start_azimuth_deg`` at each of
    ``elevation_deg`` (a number or a list: one ring each)."""
    count = table.count()
    elevations = table.numbers("elevation_deg", [20.0])
    start = table.number("start_azimuth_deg", 0.0)
    distance = table.distance(framing, table.number("distance_scale", 1.0))
    return [framing.camera(start + 360.0 * k / count, elevation, distance, table.where)
            for elevation in elevations for k in range(count)]


def sphere(table: SetTable, framing: Framing) -> list[Camera]:
    """``count`` cameras on a Fibonacci spiral, equal areas apart: over the upper hemisphere
    (``hemisphere = true``, the default: views of a model on a ground) or the whole sphere."""
    count = table.count()
    upper = table.get("hemisphere", True)
    if not isinstance(upper, bool):
        raise FsglError(f"{table.where}: hemisphere: expected true or false, got {upper!r}")
    distance = table.distance(framing, table.number("distance_scale", 1.0))
    start = table.number("start_azimuth_deg", 0.0)
    cameras = []
    for k in range(count):
        # Heights at the centres of count equal-area bands: (0, 1] above, (-1, 1) whole.
        height = 1.0 - (k + 0.5) / count if upper else 1.0 - 2.0 * (k + 0.5) / count
        cameras.append(framing.camera(start + k * GOLDEN_ANGLE_DEG, math.degrees(math.asin(height)), distance,
                                      table.where))
    return cameras


def random_views(table: SetTable, framing: Framing) -> list[Camera]:
    """``count`` cameras at uniform random azimuths, elevations uniform in ``elevation_deg``
    = [low, high] and distances in ``distance_scale`` = [low, high], from ``seed``."""
    count = table.count()
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise FsglError(f"{table.where}: seed: expected a whole number >= 0, got {seed!r}")
    low, high = table.numbers("elevation_deg", [10.0, 60.0], 2)
    near, far = table.numbers("distance_scale", [1.0, 1.5], 2)
    table.distance(framing, near)  # the nearest a camera can be
    rng = np.random.default_rng(seed)
    draws = rng.random((count, 3))
    return [framing.camera(360.0 * u, low + (high - low) * v, table.distance(framing, near + (far - near) * w),
                           table.where) for u, v, w in draws]


def listed(table: SetTable, framing: Framing) -> list[Camera]:
    """The views of ``views = [{eye, target, up, fov_y}, ...]`` (target: the framing's
    centre, up +Y, fov_y the framing's, where left out)."""
    views = table.get("views", None)
    if not isinstance(views, list) or not views or not all(isinstance(view, dict) for view in views):
        raise FsglError(f"{table.where}: views: expected a non-empty list of tables "
                        f"such as {{ eye = [0, 1, 3] }}")
    cameras = []
    for k, view in enumerate(views):
        where = f"{table.where}: view {k}"
        unknown = sorted(set(view) - {"eye", "target", "up", "fov_y"})
        if unknown:
            raise FsglError(f"{where}: unknown key {unknown[0]!r} (known: eye, target, up, fov_y)")
        if "eye" not in view:
            raise FsglError(f"{where}: needs eye = [x, y, z]")
        eye = _triple(view["eye"], f"{where}: eye")
        target = _triple(view.get("target", framing.centre), f"{where}: target")
        up, fov_y = _triple(view.get("up", (0.0, 1.0, 0.0)), f"{where}: up"), view.get("fov_y", framing.fov_y)
        if isinstance(fov_y, bool) or not isinstance(fov_y, (int, float)):
            raise FsglError(f"{where}: fov_y: expected a number, got {fov_y!r}")
        try:
            camera = Camera(eye, target, up, float(fov_y), framing.width, framing.height)
        except FsglError as exc:
            raise FsglError(f"{where}: {exc}") from None
        cameras.append(framing.checked(camera, where))
    return cameras


def _triple(value: Any, where: str) -> Vec3:
    if not isinstance(value, (list, tuple)) or len(value) != 3 or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
        raise FsglError(f"{where}: expected three numbers, got {value!r}")
    return _vec(value)


def _vec(value: Any) -> Vec3:
    return tuple(float(v) for v in value)  # type: ignore[return-value]


# kind -> the function that makes its cameras. `gltf` is fsgl.dataset.gltf_cameras's
# (it needs the model file), added by fsgl.dataset.spec.
KINDS: dict[str, Callable[[SetTable, Framing], list[Camera]]] = {
    "orbit": orbit, "sphere": sphere, "random": random_views, "list": listed}
