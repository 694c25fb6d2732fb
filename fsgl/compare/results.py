"""What `fsgl compare` measured: settings, metrics and images per map and sampler.

Plain frozen dataclasses with ``to_dict`` for JSON (fsgl.compare.report writes them);
built by fsgl.compare.run, drawn by fsgl.compare.plots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import fsgl
from fsgl.defaults import DEFAULT_AA
from fsgl.metrics import RELATIVE_MSE_EPSILON

REFERENCE = "reference"  # the sampler every other one is measured against
# The same pixel filter for every render: a box-filtered (anti-aliased) reference would
# count the aliasing of centre-sampled test images at silhouettes as sampler error.
PIXEL_FILTER = "center"


def json_number(value: float) -> float | None:
    """JSON has no NaN: a metric that does not exist (no geometry in view) is null."""
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class CompareSettings:
    """What was compared, under which settings (shared by compare and convergence)."""

    samplers: tuple[str, ...]
    environments: tuple[Path, ...]
    grid: tuple[int, int]
    reference_spp: int
    seed: int
    visibility: str                  # for the samplers and the reference alike
    width: int
    height: int
    environment_scale: float         # the scene's, applied to every map
    environment_rotation_deg: float
    warmup: bool
    aa: int = DEFAULT_AA               # anti-aliasing of every render, the reference's too

    def to_dict(self) -> dict[str, Any]:
        return {"fsgl_version": fsgl.__version__, "samplers": list(self.samplers),
                "environments": [str(p) for p in self.environments], "grid": list(self.grid),
                "reference_spp": self.reference_spp, "seed": self.seed, "visibility": self.visibility,
                "width": self.width,
                "height": self.height, "environment_scale": self.environment_scale,
                "environment_rotation_deg": self.environment_rotation_deg,
                "pixel_filter": PIXEL_FILTER, "aa": self.aa, "warmup": self.warmup,
                "relative_mse_epsilon": RELATIVE_MSE_EPSILON}


@dataclass(frozen=True)
class Metrics:
    """Errors of one image against the reference; ``*_object`` only over pixels covered by
    geometry (NaN when none is)."""

    rel_mse: float
    rmse: float
    flip: float
    rel_mse_object: float
    rmse_object: float
    flip_object: float

    def to_dict(self) -> dict[str, float | None]:
        return {name: json_number(value) for name, value in vars(self).items()}


@dataclass(frozen=True)
class Measurement:
    """One sampler rendered once at one M: its errors and its render time (seconds)."""

    sampler: str
    spp: int
    metrics: Metrics
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {"sampler": self.sampler, "spp": self.spp, **self.metrics.to_dict(),
                "seconds": self.seconds}


@dataclass(frozen=True)
class SamplerResult:
    """A Measurement with its image (H, W, 3 linear) and per-pixel FLIP map (H, W)."""

    measurement: Measurement
    image: np.ndarray = field(repr=False)
    flip_map: np.ndarray = field(repr=False)

    @property
    def metrics(self) -> Metrics:
        return self.measurement.metrics

    @property
    def seconds(self) -> float:
        return self.measurement.seconds


@dataclass(frozen=True)
class MapComparison:
    """Everything rendered under one environment map."""

    environment: Path
    reference: np.ndarray = field(repr=False)
    reference_seconds: float
    object_mask: np.ndarray = field(repr=False)          # (H, W) bool, pixels covered by geometry
    environment_preview: np.ndarray = field(repr=False)  # small linear copy of the (scaled) map
    samplers: dict[str, SamplerResult]                   # in the order they were asked for

    @property
    def name(self) -> str:
        return self.environment.stem

    def to_dict(self) -> dict[str, Any]:
        return {"environment": str(self.environment), "reference_seconds": self.reference_seconds,
                "object_fraction": float(self.object_mask.mean()),
                "samplers": [s.measurement.to_dict() for s in self.samplers.values()]}


@dataclass(frozen=True)
class ComparisonResult:
    settings: CompareSettings
    spp: int
    maps: tuple[MapComparison, ...]

    def references(self) -> dict[Path, np.ndarray]:
        """The reference images by map, for ``convergence(..., references=...)``."""
        return {m.environment: m.reference for m in self.maps}

    def to_dict(self) -> dict[str, Any]:
        return {"settings": {**self.settings.to_dict(), "spp": self.spp},
                "maps": [m.to_dict() for m in self.maps]}


@dataclass(frozen=True)
class MapConvergence:
    environment: Path
    reference_seconds: float | None          # None: the reference was given, not rendered
    curves: dict[str, tuple[Measurement, ...]]  # per sampler, one Measurement per M

    @property
    def name(self) -> str:
        return self.environment.stem

    def to_dict(self) -> dict[str, Any]:
        return {"environment": str(self.environment), "reference_seconds": self.reference_seconds,
                "samplers": {name: [m.to_dict() for m in curve] for name, curve in self.curves.items()}}


@dataclass(frozen=True)
class ConvergenceResult:
    settings: CompareSettings
    spp_values: tuple[int, ...]
    maps: tuple[MapConvergence, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"settings": {**self.settings.to_dict(), "spp_values": list(self.spp_values)},
                "maps": [m.to_dict() for m in self.maps]}
