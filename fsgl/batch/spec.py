"""`fsgl batch` specs: a [batch] table whose lists multiply into jobs, and [[job]] tables.

    [batch]
    scenes = ["scene.toml"]        # scene files; needed unless there are [[job]] tables
    envs = ["a.exr", "b.exr"]      # maps replacing the scene's (default: each scene's own)
    env_rotations = [0, 90, 180]   # degrees (default: the scene's)
    env_scales = [1.0, 2.0]        # (default: the scene's; a map on a model: 1, as fsgl render)
    samplers = ["mis", "fs"]       # default fs-product (fsgl.defaults)
    spp = [8, 32]                  # M (default: the sampler's)
    seeds = [0, 1]                 # default 0
    width = 64                     # these too take one value or a list
    height = 48
    visibility = "exact"
    grid = "16x64"
    aa = 4                         # anti-aliasing's sub-pixel positions (1: pixel centres)
    aovs = ["depth", "object"]     # not multiplied: AOV channels in every job's EXR (docs/guide/aovs.md)
    up = "+z"                      # not multiplied: the models' up axis (fsgl render --up; default +y)
    png = true                     # not multiplied: also write DIR/<id>.png ...
    exposure = 0.0                 # ... at this exposure (stops)

    [[job]]                        # one job: the singular keys, and an optional readable id
    id = "hero"
    scene = "scene.toml"
    env = "sky.exr"
    env_rotation = 45
    sampler = "fs-mis"
    aovs = ["normal"]              # this job's AOVs (default none)
    up = "+z"                      # a model's up axis (an error with a scene file)

Relative paths resolve against the spec file's folder (a dict: ``base_dir`` or the working
directory). Every value is checked, and every scene and map must exist, before anything renders.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from fsgl.aovs import check_aovs
from fsgl.arguments import parse_grid
from fsgl.batch.jobs import JOB_NAME, Job, OutputOptions
from fsgl.batch.scenes import check_scene_file
from fsgl.model import DEFAULT_UP, is_model_file, up_rotation
from fsgl.defaults import DEFAULT_AA, DEFAULT_GRID, DEFAULT_SAMPLER, DEFAULT_SEED, DEFAULT_VISIBILITY, MAX_AA
from fsgl.errors import FsglError
from fsgl.sampling import SAMPLERS
from fsgl.scene import MAX_IMAGE_SIDE, read_toml
from fsgl.settings import RenderSettings
from fsgl.visibility import MODES

MAX_JOBS = 1_000_000  # a typo in a list should not silently become a week of renders

Parse = Callable[[Any, Path], Any]  # (TOML value, spec folder) -> Job field value; ValueError if bad


@dataclass(frozen=True)
class BatchSpec:
    """A checked batch spec (load_spec makes one).

    Attributes:
        jobs: every job, the [batch] lists multiplied out and the [[job]] tables.
        outputs: what every job writes besides its EXR (PNG, exposure).
        source: the spec's file, for messages.
    """

    jobs: tuple[Job, ...]
    outputs: OutputOptions = OutputOptions()
    source: str = "batch spec"


# -- values -----------------------------------------------------------------------------------------
def _file(value: Any, base: Path) -> Path:
    if not isinstance(value, str) or not value.strip() or not value.isprintable():
        raise ValueError(f"expected a file name, got {value!r}")
    return Path(os.path.normpath(base / value))


def _scene(value: Any, base: Path) -> Path:
    try:
        return check_scene_file(_file(value, base))
    except FsglError as exc:
        raise ValueError(str(exc)) from None


def _map(value: Any, base: Path) -> Path:
    path = _file(value, base)
    if not path.is_file():
        raise ValueError(f"environment map not found: {path}")
    return path


def _integer(value: Any, base: Path, low: int = -2**63, high: int = 2**63 - 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"expected a whole number from {low} to {high}, got {value!r}")
    return value


def _number(value: Any, base: Path) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    return float(value)


def _name(choices: Mapping[str, Any], what: str) -> Parse:
    def parse(value: Any, base: Path) -> str:
        if value not in choices:
            raise ValueError(f"unknown {what} {value!r} (known: {', '.join(choices)})")
        return value
    return parse


def _grid(value: Any, base: Path) -> tuple[int, int]:
    try:
        return parse_grid(value) if isinstance(value, str) else parse_grid("x".join(map(str, value)))
    except (argparse.ArgumentTypeError, TypeError) as exc:
        raise ValueError(f"expected R1xR2 such as 16x64 ({exc})") from None


# Job field -> (its list key in [batch], its parser, its default); [[job]] uses the field's name.
FIELDS: dict[str, tuple[str, Parse, Any]] = {
    "scene": ("scenes", _scene, None),
    "env": ("envs", _map, None),
    "env_rotation": ("env_rotations", _number, None),
    "env_scale": ("env_scales", _number, None),
    "sampler": ("samplers", _name(SAMPLERS, "sampler"), DEFAULT_SAMPLER),
    "spp": ("spp", lambda v, b: _integer(v, b, 1), None),
    "seed": ("seeds", _integer, DEFAULT_SEED),
    "width": ("width", lambda v, b: _integer(v, b, 1, MAX_IMAGE_SIDE), None),
    "height": ("height", lambda v, b: _integer(v, b, 1, MAX_IMAGE_SIDE), None),
    "visibility": ("visibility", _name(MODES, "visibility mode"), DEFAULT_VISIBILITY),
    "grid": ("grid", _grid, DEFAULT_GRID),
    "aa": ("aa", lambda v, b: _integer(v, b, 1, MAX_AA), DEFAULT_AA),
}
OUTPUT_KEYS = ("png", "exposure")
# A list that is not multiplied: every job of [batch] gets the same AOVs (and a [[job]] its own).
AOV_KEY = "aovs"
# Not multiplied either: the up axis of every model of [batch] (its scene files keep theirs).
UP_KEY = "up"


def _aovs(container: dict[str, Any], where: str) -> tuple[str, ...]:
    value = container.get(AOV_KEY, [])
    if not isinstance(value, list) or not all(isinstance(name, str) for name in value):
        raise FsglError(f"{where} {AOV_KEY}: expected a list of AOV names such as [\"depth\"], got {value!r}")
    try:
        return check_aovs(value)
    except FsglError as exc:
        raise FsglError(f"{where} {AOV_KEY}: {exc}") from None


def _up(container: dict[str, Any], where: str) -> str:
    """The up axis named in ``container`` (fsgl.model.up_rotation's one-line error), normalised."""
    value = container.get(UP_KEY, DEFAULT_UP)
    try:
        up_rotation(value)
    except FsglError as exc:
        raise FsglError(f"{where} {UP_KEY}: {exc}") from None
    return value.strip().lower()


# -- tables -----------------------------------------------------------------------------------------
def load_spec(source: str | Path | Mapping[str, Any], base_dir: Path | None = None) -> BatchSpec:
    """The jobs of a spec file (TOML) or of the same structure as a dict, every value checked."""
    if isinstance(source, Mapping):
        data, base, where = dict(source), Path(base_dir or Path.cwd()).resolve(), "batch spec"
    else:
        path = Path(source)
        data, base, where = read_toml(path, "batch spec"), path.resolve().parent, str(path)
    unknown = sorted(set(data) - {"batch", "job"})
    if unknown:
        raise FsglError(f"{where}: unknown section {unknown[0]!r} (known: batch, job)")
    table = data.get("batch", {})
    entries = data.get("job", [])
    if not isinstance(table, dict) or not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise FsglError(f"{where}: write [batch] as one table and each job as [[job]]")
    outputs = _outputs(table, where)
    jobs = _product(table, base, where) + [_single(entry, base, f"{where}: job {n}") for n, entry in
                                           enumerate(entries, 1)]
    if not jobs:
        raise FsglError(f"{where}: no jobs; give [batch] scenes = [...] or [[job]] tables")
    seen: dict[str, Job] = {}
    for job in jobs:
        if job.id in seen:
            raise FsglError(f"{where}: job {job.id} is listed twice")
        seen[job.id] = job
    return BatchSpec(tuple(jobs), outputs, where)


def _outputs(table: dict[str, Any], where: str) -> OutputOptions:
    png, exposure = table.get("png", False), table.get("exposure", 0.0)
    if not isinstance(png, bool):
        raise FsglError(f"{where}: [batch] png: expected true or false, got {png!r}")
    try:
        return OutputOptions(png, _number(exposure, Path()))
    except ValueError as exc:
        raise FsglError(f"{where}: [batch] exposure: {exc}") from None


def _product(table: dict[str, Any], base: Path, where: str) -> list[Job]:
    """The jobs of [batch]: every combination of its lists, scenes outermost (so that jobs
    of one scene, and then of one map, are neighbours)."""
    keys = {key: name for name, (key, _, _) in FIELDS.items()}
    unknown = sorted(set(table) - set(keys) - set(OUTPUT_KEYS) - {AOV_KEY, UP_KEY})
    if unknown:
        raise FsglError(f"{where}: [batch]: unknown key {unknown[0]!r} "
                        f"(known: {', '.join([*keys, AOV_KEY, UP_KEY, *OUTPUT_KEYS])})")
    aovs = _aovs(table, f"{where}: [batch]")
    up = _up(table, f"{where}: [batch]")
    if "scenes" not in table:
        if set(table) - set(OUTPUT_KEYS) - {AOV_KEY}:
            raise FsglError(f"{where}: [batch] needs scenes = [...]")
        return []
    choices: dict[str, list[Any]] = {}
    for name, (key, parse, default) in FIELDS.items():
        values = table.get(key, [default])
        values = values if isinstance(values, list) else [values]
        if not values:
            raise FsglError(f"{where}: [batch] {key} is empty")
        try:
            choices[name] = [value if key not in table else parse(value, base) for value in values]
        except ValueError as exc:
            raise FsglError(f"{where}: [batch] {key}: {exc}") from None
    count = math.prod(len(values) for values in choices.values())
    if count > MAX_JOBS:
        raise FsglError(f"{where}: [batch] multiplies into {count} jobs, more than {MAX_JOBS}")
    return [_job(dict(zip(choices, combination)), base, f"{where}: [batch]", aovs=aovs, up=up)
            for combination in itertools.product(*choices.values())]


def _single(entry: dict[str, Any], base: Path, where: str) -> Job:
    unknown = sorted(set(entry) - set(FIELDS) - {"id", AOV_KEY, UP_KEY})
    if unknown:
        raise FsglError(f"{where}: unknown key {unknown[0]!r} (known: id, {', '.join(FIELDS)}, {AOV_KEY}, {UP_KEY})")
    if "scene" not in entry:
        raise FsglError(f"{where}: needs scene = \"...\"")
    name = entry.get("id")
    if name is not None and (not isinstance(name, str) or not JOB_NAME.fullmatch(name)):
        raise FsglError(f"{where}: id {name!r} must be letters, digits, '.', '_' or '-' (at most 120)")
    values = {}
    for field, (_, parse, default) in FIELDS.items():
        try:
            values[field] = parse(entry[field], base) if field in entry else default
        except ValueError as exc:
            raise FsglError(f"{where}: {field}: {exc}") from None
    up = _up(entry, f"{where}:")
    if up != DEFAULT_UP and not is_model_file(values["scene"]):
        raise FsglError(f"{where}: up {up} is for a model file: a scene file places its own objects (rotate_deg)")
    return _job(values, base, where, name, _aovs(entry, f"{where}:"), up)


def _job(values: dict[str, Any], base: Path, where: str, name: str | None = None,
         aovs: tuple[str, ...] = (), up: str = DEFAULT_UP) -> Job:
    try:
        settings = RenderSettings(values["sampler"], values["spp"], values["grid"], values["seed"],
                                  values["visibility"]).checked()
    except FsglError as exc:
        raise FsglError(f"{where}: {values['sampler']}: {exc}") from None
    assert settings.spp is not None
    up = up if is_model_file(values["scene"]) else DEFAULT_UP  # [batch] up: its models only
    return Job(values["scene"], settings.sampler, settings.spp, settings.seed, settings.grid, settings.visibility,
               values["env"], values["env_rotation"], values["width"], values["height"], name, base, aovs,
               values["env_scale"], up, values["aa"])
