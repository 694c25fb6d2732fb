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
    background = "transparent"     # RGBA without sky and backdrops (default "environment")
    cameras = [0, "front"]         # a glTF model's own cameras (fsgl render --camera; default: the framing)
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

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from fsgl.batch.fields import (AOV_KEY, FIELDS, OUTPUT_KEYS, UP_KEY, aovs_value, make_job, number_value,
                               up_value)
from fsgl.batch.jobs import JOB_NAME, Job, OutputOptions
from fsgl.dataset.spec import DatasetSpec, load_dataset
from fsgl.errors import FsglError
from fsgl.model import DEFAULT_UP, is_model_file
from fsgl.scene import read_toml

MAX_JOBS = 1_000_000  # a typo in a list should not silently become a week of renders


@dataclass(frozen=True)
class BatchSpec:
    """A checked batch spec (load_spec makes one).

    Attributes:
        jobs: every job, the [batch] lists multiplied out and the [[job]] tables.
        outputs: what every job writes besides its EXR (PNG, exposure).
        source: the spec's file, for messages.
        dataset: a [dataset] spec's data set (its frames are the jobs), written when all are done.
    """

    jobs: tuple[Job, ...]
    outputs: OutputOptions = OutputOptions()
    source: str = "batch spec"
    dataset: DatasetSpec | None = None


# -- tables -----------------------------------------------------------------------------------------
def load_spec(source: str | Path | Mapping[str, Any], base_dir: Path | None = None) -> BatchSpec:
    """The jobs of a spec file (TOML) or of the same structure as a dict, every value checked."""
    if isinstance(source, Mapping):
        data, base, where = dict(source), Path(base_dir or Path.cwd()).resolve(), "batch spec"
    else:
        path = Path(source)
        data, base, where = read_toml(path, "batch spec"), path.resolve().parent, str(path)
    if "dataset" in data:
        if set(data) - {"dataset"}:
            raise FsglError(f"{where}: a data set spec has [dataset] only, not [batch] or [[job]]")
        jobs, outputs, dataset = load_dataset(data["dataset"], base, where)
        return BatchSpec(_unique(jobs, where), outputs, where, dataset)
    unknown = sorted(set(data) - {"batch", "job"})
    if unknown:
        raise FsglError(f"{where}: unknown section {unknown[0]!r} (known: batch, job, dataset)")
    table = data.get("batch", {})
    entries = data.get("job", [])
    if not isinstance(table, dict) or not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise FsglError(f"{where}: write [batch] as one table and each job as [[job]]")
    outputs = _outputs(table, where)
    jobs = _product(table, base, where) + [_single(entry, base, f"{where}: job {n}") for n, entry in
                                           enumerate(entries, 1)]
    if not jobs:
        raise FsglError(f"{where}: no jobs; give [batch] scenes = [...] or [[job]] tables")
    return BatchSpec(_unique(jobs, where), outputs, where)


def _unique(jobs: list[Job], where: str) -> tuple[Job, ...]:
    seen: set[str] = set()
    for job in jobs:
        if job.id in seen:
            raise FsglError(f"{where}: job {job.id} is listed twice")
        seen.add(job.id)
    return tuple(jobs)


def _outputs(table: dict[str, Any], where: str) -> OutputOptions:
    png, exposure = table.get("png", False), table.get("exposure", 0.0)
    if not isinstance(png, bool):
        raise FsglError(f"{where}: [batch] png: expected true or false, got {png!r}")
    try:
        return OutputOptions(png, number_value(exposure, Path()))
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
    aovs = aovs_value(table, f"{where}: [batch]")
    up = up_value(table, f"{where}: [batch]")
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
    return [make_job(dict(zip(choices, combination)), base, f"{where}: [batch]", aovs=aovs, up=up)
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
    up = up_value(entry, f"{where}:")
    if up != DEFAULT_UP and not is_model_file(values["scene"]):
        raise FsglError(f"{where}: up {up} is for a model file: a scene file places its own objects (rotate_deg)")
    return make_job(values, base, where, name, aovs_value(entry, f"{where}:"), up)


