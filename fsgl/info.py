"""`fsgl info`: the headless context fsgl would render on (backend, EGL device and why), the
EGL devices, the driver's vendor, renderer and version, and the driver limits fsgl checks;
`fsgl info MODEL`: a glTF model's cameras (what `--camera` picks) and lights as well."""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

import moderngl

from fsgl.arguments import EXAMPLES, add_gl_options
from fsgl.errors import FsglError
from fsgl.gl import buffer_textures
from fsgl.gl.bindings import BINDING_FREE, FREE_BINDINGS, TEXTURE_UNITS
from fsgl.gl.context import DEVICE_VARIABLE, GL_VARIABLE, create_headless_context, headless_of
from fsgl.gl.egl_devices import EglDevices, list_egl_devices
from fsgl.gltf_cameras import gltf_cameras
from fsgl.gltf_lights import gltf_lights
from fsgl.model import DEFAULT_UP, GLTF_SUFFIXES, up_rotation
from fsgl.visibility.voxel import LOCAL_SIZE

VARIABLES = (GL_VARIABLE, DEVICE_VARIABLE, "CUDA_VISIBLE_DEVICES")


@dataclass(frozen=True)
class Limit:
    name: str                                 # the ctx.info key
    used_for: str
    needed: Callable[[Any], bool] | None = None  # whether the value is enough for fsgl; None: no fixed need


# Every limit that fsgl's code reads from ctx.info (tests/test_info.py keeps this in step).
LIMITS = (
    Limit("GL_MAX_TEXTURE_SIZE", "image side, environment map width, cube atlas side"),
    Limit("GL_MAX_TEXTURE_BUFFER_SIZE", "buffer texture texels: environment map (W x H), its tables, BVH (3 a triangle)"),
    Limit("GL_MAX_VIEWPORT_DIMS", "image size, cube atlas"),
    Limit("GL_MAX_SHADER_STORAGE_BLOCK_SIZE",
          "bytes: G-buffer face normals (16 a triangle), voxel bits, environment map (H x (W + 1) x 4, an older limit)"),
    Limit("GL_MAX_SHADER_STORAGE_BUFFER_BINDINGS", f"storage bindings 0..{BINDING_FREE + FREE_BINDINGS - 1}",
          lambda value: value >= BINDING_FREE + FREE_BINDINGS),
    Limit("GL_MAX_COMBINED_TEXTURE_IMAGE_UNITS", f"texture units 0..{max(TEXTURE_UNITS.values())}",
          lambda value: value > max(TEXTURE_UNITS.values())),
    Limit("GL_MAX_COMPUTE_WORK_GROUP_COUNT", "voxeliser dispatches, 65535 groups at most (GL 4.3's least)",
          lambda value: value[0] >= 65535),
    Limit("GL_MAX_COMPUTE_WORK_GROUP_SIZE", f"compute local size {LOCAL_SIZE}", lambda value: value[0] >= LOCAL_SIZE),
    Limit("GL_MAX_COMPUTE_WORK_GROUP_INVOCATIONS", f"compute local size {LOCAL_SIZE}",
          lambda value: value >= LOCAL_SIZE),
)


def add_info_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser("info", help="the GL backend and device fsgl uses, the driver and its limits",
                                   examples=EXAMPLES["info"])
    parser.add_argument("model", nargs="?", type=Path, default=None, metavar="MODEL",
                        help="a glTF model (.gltf, .glb): also list its cameras (for render --camera) and lights")
    add_gl_options(parser)


def camera_lines(path: Path, up: str = DEFAULT_UP) -> list[str]:
    """One line per camera of the glTF ``path``: index, name, field of view (orthographic:
    its height in world units), aspect ratio, eye and view direction (in fsgl's world, the
    model turned by ``up``)."""
    if path.suffix.lower() not in GLTF_SUFFIXES or not path.is_file():
        raise FsglError(f"{path}: not a glTF file (.gltf, .glb) to list cameras of")
    cameras = gltf_cameras(path, np.asarray(up_rotation(up), dtype=np.float64))
    lines = [f"cameras of {path.name}: {len(cameras) or 'none'}"]
    for index, camera in enumerate(cameras):
        aspect = f"{camera.aspect:.4g}" if camera.aspect else "not given"
        direction = np.subtract(camera.target, camera.eye)
        view = (f"orthographic, {camera.ortho_height:.4g} units high" if camera.projection == "orthographic"
                else f"fov_y {camera.fov_y:.4g} deg")
        lines.append(f"  {index}  {camera.name!r}  {view}, aspect {aspect}, "
                     f"eye {[round(v, 4) for v in camera.eye]}, looking {[round(float(v), 4) for v in direction]}")
    return lines


def light_lines(path: Path, up: str = DEFAULT_UP) -> list[str]:
    """One line per KHR_lights_punctual light of the glTF ``path`` (none: no lines): index,
    name, kind, colour × intensity, where it is and where it shines (fsgl's world)."""
    def rounded(vector: Any) -> list[float]:
        return [round(float(v), 4) + 0.0 for v in vector]  # + 0.0: no -0.0

    lines = []
    for index, light in enumerate(gltf_lights(path, np.asarray(up_rotation(up), dtype=np.float64))):
        where = "" if light.kind == "directional" else f", at {rounded(light.position)}"
        aim = "" if light.kind == "point" else f", shining {rounded(light.unit_direction)}"
        cones = f", cones {light.inner_cone_deg:.4g}-{light.outer_cone_deg:.4g} deg" if light.kind == "spot" else ""
        lines.append(f"  {index}  {light.name!r}  {light.kind}, {light.intensity:.4g} x {list(light.color)}"
                     f"{where}{aim}{cones}")
    return [f"lights of {path.name}: {len(lines)}", *lines] if lines else []


def cmd_info(args: argparse.Namespace) -> int:
    # A bad file fails first.
    model_lines = [*camera_lines(args.model), *light_lines(args.model)] if args.model is not None else []
    devices = list_egl_devices()
    try:
        ctx = create_headless_context(args.gl, args.device)
    except FsglError:
        print(report(devices, None))  # the devices still help; the one-line error follows
        raise
    try:
        print(report(devices, ctx))
    finally:
        ctx.release()
    if model_lines:
        print("\n".join(model_lines))
    return 0


def report(devices: EglDevices, ctx: moderngl.Context | None) -> str:
    headless = headless_of(ctx) if ctx is not None else None
    lines = []
    if headless is not None:
        device = f", EGL device {headless.device}" if headless.device is not None else ""
        lines.append(f"backend      {headless.backend}{device} ({headless.why})")
    set_variables = [f"{name}={os.environ[name]!r}" for name in VARIABLES if name in os.environ]
    lines.append(f"variables    {', '.join(set_variables) or 'none of ' + ', '.join(VARIABLES)}")
    lines.append(f"EGL devices  {len(devices.devices)}" + (f" ({devices.problem})" if devices.problem else ""))
    in_use = headless.device if headless is not None else None
    lines += [f"  {'*' if d.index == in_use else ' '} {d.describe()}" for d in devices.devices]
    if ctx is None:
        return "\n".join(lines)
    # moderngl's info lacks the buffer textures' limit (fsgl/gl/buffer_textures.py asks GL).
    info = {**ctx.info, "GL_MAX_TEXTURE_BUFFER_SIZE": buffer_textures.max_texels(ctx)}
    lines += [f"GL vendor    {info.get('GL_VENDOR')}", f"GL renderer  {info.get('GL_RENDERER')}",
              f"GL version   {info.get('GL_VERSION')}", "limits fsgl checks:"]
    width = max(len(limit.name) for limit in LIMITS)
    for limit in LIMITS:
        value = info.get(limit.name)
        verdict = "" if limit.needed is None or value is None else ("" if limit.needed(value) else "  TOO SMALL")
        lines.append(f"  {limit.name:<{width}}  {_value(value):<24}{limit.used_for}{verdict}")
    return "\n".join(lines)


def _value(value: Any) -> str:
    if value is None:
        return "not reported"
    if isinstance(value, tuple):
        return " x ".join(str(v) for v in value)
    if isinstance(value, int) and value >= 2**20 and value % 2**20 == 0:
        return f"{value} ({value // 2**20} Mi)"  # bytes or texels: the column says which
    return str(value)
