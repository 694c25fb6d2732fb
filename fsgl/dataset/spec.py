"""A data set spec: one scene or model, camera sets, lighting, and what each frame writes.

    [dataset]
    scene = "duck.glb"           # a model file (framed, on a ground) or a scene file (.toml)
    up = "+y"                    # a model's up axis, as fsgl render --up
    ground = true                # a model on a ground (false: the model alone)
    width = 256                  # the frames' size (default: the default camera's)
    height = 256
    sampler = "fs-product"       # sampler, spp, seed, visibility, grid, aa, background as in [batch]
    aovs = ["depth", "normal"]   # AOV channels in every frame's EXR
    png = true                   # the frames' PNGs (default true: transforms.json names them)
    masks = true                 # instance masks, boxes, visible fractions (COCO, BOP)
    objects = ["body"]           # the objects annotated (default: all but a model's ground)

    [[dataset.cameras]]          # one table per camera set (fsgl/dataset/cameras.py)
    kind = "orbit"               # orbit, sphere, random, list, gltf
    count = 24
    elevation_deg = 20

    [dataset.lighting]           # optional (fsgl/dataset/lighting.py)
    envs = ["sky.exr"]

Every frame is a job of the batch (its id: the set's name and index, ``orbit-007``); the
data set's files (fsgl/dataset/write.py) are written once every frame is done.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fsgl.batch.fields import FIELDS, aovs_value, make_job, number_value, up_value
from fsgl.batch.jobs import Job, OutputOptions
from fsgl.batch.scenes import load_batch_scene
from fsgl.dataset.cameras import KINDS, MAX_CAMERAS, DatasetCamera, Framing, SetTable
from fsgl.dataset.lighting import Lighting, lighting_draws
from fsgl.errors import FsglError
from fsgl.gltf_cameras import gltf_cameras
from fsgl.model import DEFAULT_UP, GLTF_SUFFIXES, is_model_file, up_rotation
from fsgl.scene import Camera, SceneObject

SETTINGS = ("sampler", "spp", "seed", "visibility", "grid", "aa", "background", "width", "height")
KEYS = ("scene", "up", "ground", *SETTINGS, "aovs", "png", "exposure", "masks", "objects", "cameras", "lighting")
GLTF_KIND = "gltf"


@dataclass(frozen=True)
class DatasetFrame:
    id: str
    camera: Camera
    lighting: Lighting


@dataclass(frozen=True)
class DatasetSpec:
    """A checked data set: its frames and what its files say about them.

    Attributes:
        scene: the scene or model file.
        frames: every camera of every set, in the spec's order.
        objects: the annotated objects (world placement included), in annotation order.
        indices: their indices among the scene's objects (the `object` AOV's ids).
        masks: whether the frames write masks (COCO and BOP need them).
        image_suffix: the frame image transforms.json and COCO name (.png, else .exr).
    """

    scene: Path
    frames: tuple[DatasetFrame, ...]
    objects: tuple[SceneObject, ...]
    indices: tuple[int, ...]
    masks: bool = True
    image_suffix: str = ".png"


def _flag(table: dict[str, Any], key: str, default: bool, where: str) -> bool:
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise FsglError(f"{where}: {key}: expected true or false, got {value!r}")
    return value


def load_dataset(table: Any, base: Path, where: str) -> tuple[list[Job], OutputOptions, DatasetSpec]:
    """The frames of a [dataset] ``table`` as jobs, the images they write and the data set."""
    where = f"{where}: [dataset]"
    if not isinstance(table, dict):
        raise FsglError(f"{where}: write [dataset] as a table")
    unknown = sorted(set(table) - set(KEYS))
    if unknown:
        raise FsglError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(KEYS)})")
    if "scene" not in table:
        raise FsglError(f"{where}: needs scene = \"model.glb\" (or a scene file)")
    values = {}
    for name in ("scene", *SETTINGS):
        _, parse, default = FIELDS[name]
        try:
            values[name] = parse(table[name], base) if name in table else default
        except ValueError as exc:
            raise FsglError(f"{where}: {name}: {exc}") from None
    scene_path = values["scene"]
    up, ground = up_value(table, where), _flag(table, "ground", True, where)
    if not is_model_file(scene_path) and (up != DEFAULT_UP or not ground):
        raise FsglError(f"{where}: up and ground are for a model file: a scene file places its own objects")
    png, masks = _flag(table, "png", True, where), _flag(table, "masks", True, where)
    try:
        outputs = OutputOptions(png, number_value(table.get("exposure", 0.0), base))
    except ValueError as exc:
        raise FsglError(f"{where}: exposure: {exc}") from None

    scene = load_batch_scene(scene_path, up, ground)
    defaults = scene.camera
    width, height = values["width"] or defaults.width, values["height"] or defaults.height
    model = scene.objects[:-1] if is_model_file(scene_path) and ground else scene.objects  # the ground is fsgl's
    framing = Framing.of_model(model, width, height) if is_model_file(scene_path) else \
        Framing.of_scene(scene, width, height)
    cameras = _cameras(table.get("cameras"), framing, scene_path, up, where)
    lights = lighting_draws(table.get("lighting"), len(cameras), base, FIELDS["env"][1], f"{where} lighting")
    indices = _annotated(table, scene.objects, len(model), where)

    aovs = aovs_value(table, where)
    jobs = []
    for view, light in zip(cameras, lights):
        frame_values = {**values, "env": light.env, "env_rotation": light.rotation_deg, "env_scale": light.scale,
                        "width": view.camera.width, "height": view.camera.height}
        jobs.append(make_job(frame_values, base, where, view.id, aovs, up, camera=view.camera, ground=ground,
                             annotate=indices if masks else None))
    dataset = DatasetSpec(scene_path, tuple(DatasetFrame(v.id, v.camera, light) for v, light in zip(cameras, lights)),
                          tuple(scene.objects[k] for k in indices), indices, masks, ".png" if png else ".exr")
    return jobs, outputs, dataset


def _cameras(sets: Any, framing: Framing, scene: Path, up: str, where: str) -> list[DatasetCamera]:
    """Every camera of the [[dataset.cameras]] tables, each with its id."""
    if not isinstance(sets, list) or not sets or not all(isinstance(entry, dict) for entry in sets):
        raise FsglError(f"{where}: needs at least one camera set: [[dataset.cameras]] kind = \"orbit\" ...")
    cameras: list[DatasetCamera] = []
    names: set[str] = set()
    for number, entry in enumerate(sets, 1):
        here = f"{where} camera set {number}"
        kind = entry.get("kind")
        if kind not in (*KINDS, GLTF_KIND):
            raise FsglError(f"{here}: kind: expected one of {', '.join((*KINDS, GLTF_KIND))}, got {kind!r}")
        name = entry.get("name", kind)
        if not isinstance(name, str) or not name.isidentifier():
            raise FsglError(f"{here}: name: expected a plain name such as \"front\", got {name!r}")
        if name in names:
            raise FsglError(f"{here}: a second set named {name!r}; give each set of the same kind a name")
        names.add(name)
        table = SetTable(entry, f"{here} ({kind})")
        if kind == GLTF_KIND:
            if scene.suffix.lower() not in GLTF_SUFFIXES:
                raise FsglError(f"{here}: kind gltf takes the cameras of a .gltf or .glb model, not {scene.name}")
            placed = gltf_cameras(scene, np.asarray(up_rotation(up), dtype=np.float64))
            if not placed:
                raise FsglError(f"{here}: {scene.name} has no camera")
            orthographic = [camera.name for camera in placed if camera.projection == "orthographic"]
            if orthographic:  # transforms.json, cameras.json and BOP hold pinhole intrinsics only
                raise FsglError(f"{here}: camera {orthographic[0]!r} of {scene.name} is orthographic; data sets "
                                f"write pinhole intrinsics (transforms.json, cameras.json, BOP): list its "
                                f"perspective views with kind list instead")
            views = [framing.checked(camera.camera(height=framing.height), here) for camera in placed]
        else:
            views = KINDS[kind](table, framing)
        table.done()
        digits = max(3, len(str(len(views) - 1)))
        cameras += [DatasetCamera(f"{name}-{k:0{digits}d}", camera) for k, camera in enumerate(views)]
    if len(cameras) > MAX_CAMERAS:
        raise FsglError(f"{where}: {len(cameras)} cameras, more than {MAX_CAMERAS}")
    return cameras


def _annotated(table: dict[str, Any], objects: tuple[SceneObject, ...], count: int, where: str) -> tuple[int, ...]:
    """The indices of the objects annotated: ``objects = [names]``, else the first ``count``
    (a model's, its ground left out)."""
    if "objects" not in table:
        return tuple(range(count))
    names = table["objects"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise FsglError(f"{where}: objects: expected a list of object names, got {names!r}")
    known = [obj.name for obj in objects]
    indices = []
    for name in dict.fromkeys(names):
        if name not in known:
            raise FsglError(f"{where}: objects: no object named {name!r} (the scene's: {', '.join(known)})")
        indices += [k for k, obj in enumerate(objects) if obj.name == name]
    return tuple(indices)
