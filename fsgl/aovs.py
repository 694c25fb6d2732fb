"""AOVs (arbitrary output variables): depth, normal, albedo, position, object and coverage
beside the colour.

Everything about them is here: their names, their arrays, how each comes from the G-buffer's
targets (fsgl/passes/gbuffer_layout.py), how sub-pixel jitters combine, and their EXR channels
(docs/conventions.md 8). The G-buffer already holds them all, so an AOV costs one G-buffer
pass per jitter and a read-back, never a lighting pass.

Two kinds, by what a pixel's value must be. A *point* AOV (depth, normal, position, object)
is one sample, at the pixel centre, whatever the colour's positions: a value that a surface
under the pixel has, never a blend of two surfaces (a silhouette's depth halfway to the sky
is a flying pixel in a point cloud; Cycles' Z pass takes one sample for this reason). A
*box* AOV (albedo, coverage) is the mean over the colour's sub-pixel positions, as the
colour is.

    aovs = renderer.aovs(["depth", "object"])    # {"depth": (H, W) float32, "object": (H, W) int32}
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from fsgl.errors import FsglError
from fsgl.passes.gbuffer import GBuffer
from fsgl.passes.gbuffer_layout import coverage, object_index, view_depth
from fsgl.scene import Camera

Reads = Mapping[str, np.ndarray]  # G-buffer target -> (H, W, 4) float32, row 0 = top
Jitter = tuple[float, float]
BACKGROUND_OBJECT = -1
CENTRE: Jitter = (0.0, 0.0)  # where a point AOV samples its pixel


@dataclass(frozen=True)
class Aov:
    name: str
    channels: tuple[str, ...]  # its EXR channels, in order
    summary: str
    targets: tuple[str, ...]   # the G-buffer targets it reads
    compute: Callable[[Reads], np.ndarray]
    point: bool  # one sample at the pixel centre (else the mean over the colour's positions)


def _covered(reads: Reads) -> np.ndarray:
    return coverage(reads) > 0  # position.w = 1 where a triangle was rasterised, 0 cleared


def _object(reads: Reads) -> np.ndarray:
    index = np.rint(object_index(reads)).astype(np.int32)
    return np.where(_covered(reads), index, np.int32(BACKGROUND_OBJECT))


# Background pixels hold the targets' clear value, 0, in every AOV but `object`.
AOVS: dict[str, Aov] = {aov.name: aov for aov in (
    Aov("depth", ("Z",), "distance along the camera's view axis at the pixel centre; 0 on the background",
        ("normal",), view_depth, point=True),
    Aov("normal", ("N.X", "N.Y", "N.Z"), "world-space shading normal at the pixel centre, facing the camera",
        ("normal",), lambda reads: reads["normal"][..., :3], point=True),
    Aov("albedo", ("albedo.R", "albedo.G", "albedo.B"), "the material's colour: albedo, conductor specular or pbr base colour (textures applied), box-filtered",
        ("albedo",), lambda reads: reads["albedo"][..., :3], point=False),
    Aov("position", ("P.X", "P.Y", "P.Z"), "world-space position at the pixel centre",
        ("position",), lambda reads: reads["position"][..., :3], point=True),
    Aov("object", ("object.id",), "the [[object]] index at the pixel centre, -1 on the background",
        ("position", "geometric"), _object, point=True),
    Aov("coverage", ("A",), "the fraction of the colour's sub-pixel positions that see an object",
        ("position",), lambda reads: _covered(reads).astype(np.float32), point=False),
)}


def check_aovs(names: str | Iterable[str]) -> tuple[str, ...]:
    """The AOV names asked for (a list, or one comma-separated string), each once, in the
    order given; a one-line FsglError naming the valid ones for any other name."""
    listed = [part.strip() for part in names.split(",")] if isinstance(names, str) else list(names)
    for name in listed:
        if name not in AOVS:
            raise FsglError(f"unknown AOV {name!r}; choose from {', '.join(AOVS)}")
    return tuple(dict.fromkeys(listed))


class AovSum:
    """The AOVs ``names`` of the G-buffers at a pixel's sub-pixel positions: box AOVs their
    mean (the pixel filter the colour passes use), point AOVs the G-buffer's at ``point``
    (the centre unless a caller picks another). Where the positions leave that out (the box
    filter, a later `frame`), ``needs_point`` says so and the caller adds that G-buffer with
    ``add_point``. With no names, it reads nothing."""

    def __init__(self, names: str | Iterable[str], point: Jitter = CENTRE) -> None:
        self.aovs = [AOVS[name] for name in check_aovs(names)]
        self.point = (float(point[0]), float(point[1]))
        self.sums: dict[str, np.ndarray] = {}
        self.points: dict[str, np.ndarray] = {}
        self.count = 0

    def add(self, gbuffer: GBuffer, jitter: Jitter) -> None:
        """A G-buffer of the colour's positions: into the box AOVs' means, and the point
        AOVs' values where ``jitter`` is their point."""
        box = [aov for aov in self.aovs if not aov.point]
        if (float(jitter[0]), float(jitter[1])) == self.point:
            self.add_point(gbuffer)
        if box:
            reads = _reads(gbuffer, box)
            for aov in box:
                value = aov.compute(reads).astype(np.float64)
                self.sums[aov.name] = value if aov.name not in self.sums else self.sums[aov.name] + value
        self.count += 1

    @property
    def needs_point(self) -> bool:
        return any(aov.point and aov.name not in self.points for aov in self.aovs)

    def add_point(self, gbuffer: GBuffer) -> None:
        """The G-buffer at ``point``: the point AOVs' values (the first one given)."""
        point = [aov for aov in self.aovs if aov.point and aov.name not in self.points]
        if point:
            reads = _reads(gbuffer, point)
            self.points.update({aov.name: aov.compute(reads) for aov in point})

    def result(self) -> dict[str, np.ndarray]:
        """Arrays as the image: row 0 = top; depth, object and coverage (H, W), the others (H, W, 3)."""
        if any(not aov.point for aov in self.aovs) and not self.count:
            raise FsglError("AOVs need at least one sub-pixel jitter")
        if self.needs_point:
            raise FsglError("internal error: the point AOVs were given no G-buffer at their point")
        return {aov.name: self.points[aov.name] if aov.point else (self.sums[aov.name] / self.count).astype(np.float32)
                for aov in self.aovs}


def _reads(gbuffer: GBuffer, aovs: Iterable[Aov]) -> Reads:
    return {target: gbuffer.read(target) for target in sorted({t for aov in aovs for t in aov.targets})}


def render_aovs(render_gbuffer: Callable[[Camera, Jitter], GBuffer], camera: Camera,
                names: str | Iterable[str], jitters: Sequence[Jitter] = (CENTRE,),
                point: Jitter = CENTRE) -> dict[str, np.ndarray]:
    """The AOVs ``names`` of one G-buffer pass per sub-pixel jitter (``render_gbuffer(camera,
    jitter)``, e.g. GBufferPass.render), and one at ``point`` if they leave it out and a
    point AOV is asked for, by AovSum's rule."""
    total = AovSum(names, point)
    if not total.aovs:
        return {}
    for jitter in jitters:
        _with_gbuffer(render_gbuffer, camera, jitter, lambda gbuffer, j=jitter: total.add(gbuffer, j))
    if total.needs_point:
        _with_gbuffer(render_gbuffer, camera, total.point, total.add_point)
    return total.result()


def _with_gbuffer(render_gbuffer: Callable[[Camera, Jitter], GBuffer], camera: Camera, jitter: Jitter,
                  use: Callable[[GBuffer], None]) -> None:
    gbuffer = render_gbuffer(camera, (float(jitter[0]), float(jitter[1])))
    try:
        use(gbuffer)
    finally:
        gbuffer.release()


def exr_channels(aovs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """EXR channel name -> (H, W) float32 for write_image: the AOVs in the order given,
    each's channels in order (`object` as float32, exact for indices below 2^24)."""
    channels: dict[str, np.ndarray] = {}
    for name, array in aovs.items():
        planes = array.reshape(*array.shape[:2], -1)
        for k, channel in enumerate(AOVS[name].channels):
            channels[channel] = planes[..., k].astype(np.float32)
    return channels
