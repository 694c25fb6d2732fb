"""AOVs (arbitrary output variables): depth, normal, albedo, position and object beside the colour.

Everything about them is here: their names, their arrays, how each comes from the G-buffer's
targets (fsgl/passes/gbuffer_layout.py), how sub-pixel jitters combine, and their EXR channels
(docs/conventions.md 8). The G-buffer already holds them all, so an AOV costs one G-buffer
pass per jitter and a read-back, never a lighting pass.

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
BACKGROUND_OBJECT = -1


@dataclass(frozen=True)
class Aov:
    name: str
    channels: tuple[str, ...]  # its EXR channels, in order
    summary: str
    targets: tuple[str, ...]   # the G-buffer targets it reads
    compute: Callable[[Reads], np.ndarray]
    # Continuous AOVs are averaged over the jitters, as the colour is; an index is not a
    # quantity to average, so `object` keeps the first jitter's (exact under any filter).
    continuous: bool = True


def _covered(reads: Reads) -> np.ndarray:
    return coverage(reads) > 0  # position.w = 1 where a triangle was rasterised, 0 cleared


def _object(reads: Reads) -> np.ndarray:
    index = np.rint(object_index(reads)).astype(np.int32)
    return np.where(_covered(reads), index, np.int32(BACKGROUND_OBJECT))


# Background pixels hold the targets' clear value, 0, in every continuous AOV.
AOVS: dict[str, Aov] = {aov.name: aov for aov in (
    Aov("depth", ("Z",), "distance along the camera's view axis; 0 on the background",
        ("normal",), view_depth),
    Aov("normal", ("N.X", "N.Y", "N.Z"), "world-space shading normal, facing the camera",
        ("normal",), lambda reads: reads["normal"][..., :3]),
    Aov("albedo", ("albedo.R", "albedo.G", "albedo.B"), "the material's colour: albedo, conductor specular or pbr base colour (textures applied)",
        ("albedo",), lambda reads: reads["albedo"][..., :3]),
    Aov("position", ("P.X", "P.Y", "P.Z"), "world-space position",
        ("position",), lambda reads: reads["position"][..., :3]),
    Aov("object", ("object.id",), "the [[object]] index, -1 on the background",
        ("position", "geometric"), _object, continuous=False),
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
    """The AOVs ``names`` summed over G-buffers at a pixel's sub-pixel positions: continuous
    ones their mean (the pixel filter the colour passes use), `object` the first G-buffer's.
    With no names, it reads nothing."""

    def __init__(self, names: str | Iterable[str]) -> None:
        self.aovs = [AOVS[name] for name in check_aovs(names)]
        self.targets = sorted({target for aov in self.aovs for target in aov.targets})
        self.sums: dict[str, np.ndarray] = {}
        self.firsts: dict[str, np.ndarray] = {}
        self.count = 0

    def add(self, gbuffer: GBuffer) -> None:
        if not self.aovs:
            return
        reads = {target: gbuffer.read(target) for target in self.targets}
        for aov in self.aovs:
            if aov.continuous:
                value = aov.compute(reads).astype(np.float64)
                self.sums[aov.name] = value if aov.name not in self.sums else self.sums[aov.name] + value
            elif aov.name not in self.firsts:
                self.firsts[aov.name] = aov.compute(reads)
        self.count += 1

    def result(self) -> dict[str, np.ndarray]:
        """Arrays as the image: row 0 = top; depth and object (H, W), the others (H, W, 3)."""
        if self.aovs and not self.count:
            raise FsglError("AOVs need at least one sub-pixel jitter")
        return {aov.name: (self.sums[aov.name] / self.count).astype(np.float32) if aov.continuous
                else self.firsts[aov.name] for aov in self.aovs}


def render_aovs(render_gbuffer: Callable[[Camera, tuple[float, float]], GBuffer], camera: Camera,
                names: str | Iterable[str],
                jitters: Sequence[tuple[float, float]] = ((0.0, 0.0),)) -> dict[str, np.ndarray]:
    """The AOVs ``names`` of one G-buffer pass per sub-pixel jitter (``render_gbuffer(camera,
    jitter)``, e.g. GBufferPass.render), by AovSum's rule."""
    total = AovSum(names)
    if not total.aovs:
        return {}
    for jitter in jitters:
        gbuffer = render_gbuffer(camera, tuple(jitter))
        try:
            total.add(gbuffer)
        finally:
            gbuffer.release()
    return total.result()


def exr_channels(aovs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """EXR channel name -> (H, W) float32 for write_image: the AOVs in the order given,
    each's channels in order (`object` as float32, exact for indices below 2^24)."""
    channels: dict[str, np.ndarray] = {}
    for name, array in aovs.items():
        planes = array.reshape(*array.shape[:2], -1)
        for k, channel in enumerate(AOVS[name].channels):
            channels[channel] = planes[..., k].astype(np.float32)
    return channels
