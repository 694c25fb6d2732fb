"""The values of `fsgl batch` and data-set specs: each key's parser, its list key and default,
and the Job they make (fsgl/batch/spec.py and fsgl/dataset/spec.py share them).

A parser takes (TOML value, the spec's folder) and returns the Job field's value, or raises
ValueError with what was expected; the spec modules add where it was.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from fsgl.aovs import check_aovs
from fsgl.arguments import parse_grid
from fsgl.batch.jobs import Job
from fsgl.batch.scenes import check_scene_file
from fsgl.defaults import DEFAULT_AA, DEFAULT_GRID, DEFAULT_SAMPLER, DEFAULT_SEED, DEFAULT_VISIBILITY, MAX_AA
from fsgl.errors import FsglError
from fsgl.gltf_cameras import pick_camera
from fsgl.model import DEFAULT_UP, GLTF_SUFFIXES, is_model_file, up_rotation
from fsgl.sampling import SAMPLERS
from fsgl.scene import MAX_IMAGE_SIDE
from fsgl.settings import BACKGROUNDS, RenderSettings
from fsgl.visibility import MODES

Parse = Callable[[Any, Path], Any]  # (TOML value, spec folder) -> Job field value; ValueError if bad


def file_value(value: Any, base: Path) -> Path:
    if not isinstance(value, str) or not value.strip() or not value.isprintable():
        raise ValueError(f"expected a file name, got {value!r}")
    return Path(os.path.normpath(base / value))


def scene_value(value: Any, base: Path) -> Path:
    try:
        return check_scene_file(file_value(value, base))
    except FsglError as exc:
        raise ValueError(str(exc)) from None


def map_value(value: Any, base: Path) -> Path:
    path = file_value(value, base)
    if not path.is_file():
        raise ValueError(f"environment map not found: {path}")
    return path


def integer_value(value: Any, base: Path, low: int = -2**63, high: int = 2**63 - 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"expected a whole number from {low} to {high}, got {value!r}")
    return value


def number_value(value: Any, base: Path) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    return float(value)


def name_value(choices: Mapping[str, Any], what: str) -> Parse:
    def parse(value: Any, base: Path) -> str:
        if value not in choices:
            raise ValueError(f"unknown {what} {value!r} (known: {', '.join(choices)})")
        return value
    return parse


def camera_value(value: Any, base: Path) -> int | str:
    """A glTF model's camera: its index (from 0) or its name."""
    if isinstance(value, bool) or not (isinstance(value, int) and value >= 0 or isinstance(value, str) and value):
        raise ValueError(f"expected a camera's index (0, 1, ...) or name, got {value!r}")
    return value


def grid_value(value: Any, base: Path) -> tuple[int, int]:
    try:
        return parse_grid(value) if isinstance(value, str) else parse_grid("x".join(map(str, value)))
    except (argparse.ArgumentTypeError, TypeError) as exc:
        raise ValueError(f"expected R1xR2 such as 16x64 ({exc})") from None


# Job field -> (its list key in [batch], its parser, its default); [[job]] uses the field's name.
FIELDS: dict[str, tuple[str, Parse, Any]] = {
    "scene": ("scenes", scene_value, None),
    "env": ("envs", map_value, None),
    "env_rotation": ("env_rotations", number_value, None),
    "env_scale": ("env_scales", number_value, None),
    "sampler": ("samplers", name_value(SAMPLERS, "sampler"), DEFAULT_SAMPLER),
    "spp": ("spp", lambda v, b: integer_value(v, b, 1), None),
    "seed": ("seeds", integer_value, DEFAULT_SEED),
    "width": ("width", lambda v, b: integer_value(v, b, 1, MAX_IMAGE_SIDE), None),
    "height": ("height", lambda v, b: integer_value(v, b, 1, MAX_IMAGE_SIDE), None),
    "visibility": ("visibility", name_value(MODES, "visibility mode"), DEFAULT_VISIBILITY),
    "grid": ("grid", grid_value, DEFAULT_GRID),
    "aa": ("aa", lambda v, b: integer_value(v, b, 1, MAX_AA), DEFAULT_AA),
    "background": ("background", name_value(dict.fromkeys(BACKGROUNDS), "background"), BACKGROUNDS[0]),
    "camera": ("cameras", camera_value, None),  # a glTF model's own camera (fsgl render --camera)
}
OUTPUT_KEYS = ("png", "exposure")
# A list that is not multiplied: every job of [batch] gets the same AOVs (and a [[job]] its own).
AOV_KEY = "aovs"
# Not multiplied either: the up axis of every model of [batch] (its scene files keep theirs).
UP_KEY = "up"


def aovs_value(container: dict[str, Any], where: str) -> tuple[str, ...]:
    value = container.get(AOV_KEY, [])
    if not isinstance(value, list) or not all(isinstance(name, str) for name in value):
        raise FsglError(f"{where} {AOV_KEY}: expected a list of AOV names such as [\"depth\"], got {value!r}")
    try:
        return check_aovs(value)
    except FsglError as exc:
        raise FsglError(f"{where} {AOV_KEY}: {exc}") from None


def up_value(container: dict[str, Any], where: str) -> str:
    """The up axis named in ``container`` (fsgl.model.up_rotation's one-line error), normalised."""
    value = container.get(UP_KEY, DEFAULT_UP)
    try:
        up_rotation(value)
    except FsglError as exc:
        raise FsglError(f"{where} {UP_KEY}: {exc}") from None
    return value.strip().lower()




def make_job(values: dict[str, Any], base: Path, where: str, name: str | None = None,
             aovs: tuple[str, ...] = (), up: str = DEFAULT_UP, **frame: Any) -> Job:
    """The Job of checked ``values`` (FIELDS' names); ``frame``: a data set frame's own
    fields (camera, ground, annotate)."""
    try:
        settings = RenderSettings(values["sampler"], values["spp"], values["grid"], values["seed"],
                                  values["visibility"]).checked()
    except FsglError as exc:
        raise FsglError(f"{where}: {values['sampler']}: {exc}") from None
    assert settings.spp is not None
    up = up if is_model_file(values["scene"]) else DEFAULT_UP  # [batch] up: its models only
    model_camera = values.get("camera")
    if model_camera is not None:  # there, now: a missing camera fails the spec, not a job
        if values["scene"].suffix.lower() not in GLTF_SUFFIXES:
            raise FsglError(f"{where}: camera {model_camera!r} is a glTF model's; {values['scene'].name} is not one")
        pick_camera(values["scene"], np.asarray(up_rotation(up), dtype=np.float64), model_camera)
    return Job(values["scene"], settings.sampler, settings.spp, settings.seed, settings.grid, settings.visibility,
               values["env"], values["env_rotation"], values["width"], values["height"], name, base, aovs,
               values["env_scale"], up, values["aa"], background=values["background"],
               model_camera=model_camera, **frame)
