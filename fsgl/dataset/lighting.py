"""Randomised lighting of a data set: a map from a list, a rotation and a scale per frame
(or one draw for the whole model), from the spec's seed.

    [dataset.lighting]
    envs = ["sky.exr", "studio.hdr"]   # drawn uniformly (default: the scene's own map)
    rotation_deg = [0, 360]            # a number, or [low, high] drawn uniformly
    scale = [0.5, 2.0]                 # likewise (default: the scene's)
    per = "frame"                      # or "model": one draw for every frame
    seed = 0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from fsgl.errors import FsglError

KEYS = ("envs", "rotation_deg", "scale", "per", "seed")
PER = ("frame", "model")


@dataclass(frozen=True)
class Lighting:
    """One frame's lighting: None where the scene's own (or `fsgl render`'s default) holds."""

    env: Path | None = None
    rotation_deg: float | None = None
    scale: float | None = None


def _range(table: dict[str, Any], key: str, where: str, low_limit: float) -> tuple[float, float] | None:
    if key not in table:
        return None
    value = table[key]
    values = value if isinstance(value, list) else [value, value]
    if len(values) != 2 or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                               for v in values) or values[0] > values[1] or values[0] < low_limit:
        raise FsglError(f"{where}: {key}: expected a number or [low, high] with low <= high"
                        f"{f' and low >= {low_limit:g}' if low_limit > -math.inf else ''}, got {value!r}")
    return float(values[0]), float(values[1])


def lighting_draws(table: Any, count: int, base: Path, check_map: Callable[[Any, Path], Path],
                   where: str) -> list[Lighting]:
    """``count`` frames' lighting by the [dataset.lighting] ``table`` (None: the scene's own
    for every frame); ``check_map(value, base)`` resolves and checks a map's path
    (ValueError if bad)."""
    if table is None:
        return [Lighting()] * count
    if not isinstance(table, dict):
        raise FsglError(f"{where}: write [dataset.lighting] as a table")
    unknown = sorted(set(table) - set(KEYS))
    if unknown:
        raise FsglError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(KEYS)})")
    envs = table.get("envs", [])
    if not isinstance(envs, list):
        raise FsglError(f"{where}: envs: expected a list of map files, got {envs!r}")
    try:
        maps = [check_map(env, base) for env in envs]
    except ValueError as exc:
        raise FsglError(f"{where}: envs: {exc}") from None
    rotation = _range(table, "rotation_deg", where, -math.inf)
    scale = _range(table, "scale", where, 0.0)
    per, seed = table.get("per", "frame"), table.get("seed", 0)
    if per not in PER:
        raise FsglError(f"{where}: per: expected one of {', '.join(PER)}, got {per!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise FsglError(f"{where}: seed: expected a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)

    def draw() -> Lighting:
        # Three draws every time, used or not: adding a key does not move the others' values.
        pick, turn, gain = rng.random(3)
        return Lighting(maps[int(pick * len(maps))] if maps else None,
                        None if rotation is None else rotation[0] + (rotation[1] - rotation[0]) * float(turn),
                        None if scale is None else scale[0] + (scale[1] - scale[0]) * float(gain))

    if per == "model":
        return [draw()] * count
    return [draw() for _ in range(count)]
