"""The camera's uniforms, one set for the G-buffer and the lighting pass
(glsl/common/camera.glsl and the ray differentials of glsl/gbuffer/footprint.glsl)."""

from __future__ import annotations

import math

import moderngl
import numpy as np

from fsgl.gl.uniforms import set_uniform
from fsgl.scene import Camera


def pixel_steps(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """How a camera ray changes from one pixel to the next, right and up: perspective, its
    direction scaled to a forward component of 1; orthographic, its origin in world units.
    glsl/gbuffer/footprint.glsl's ray differentials."""
    right, up, _ = camera.basis()
    if camera.orthographic:
        pixel = camera.ortho_height / camera.height
    else:
        pixel = 2.0 * math.tan(math.radians(camera.fov_y) / 2.0) / camera.height
    return right * pixel, up * pixel  # square pixels


def camera_uniforms(camera: Camera) -> dict[str, tuple[float, ...] | bool]:
    """Every camera uniform a pass may read, by name."""
    right, up, forward = camera.basis()
    step_x, step_y = pixel_steps(camera)
    # The background's ray through NDC (x, y) is forward + x·tan_x·right + y·tan_y·up:
    # parallel rays (orthographic) all see the environment along forward.
    t = 0.0 if camera.orthographic else math.tan(math.radians(camera.fov_y) / 2.0)
    vectors = {"eye": camera.eye, "camera_right": right, "camera_up": up, "camera_forward": forward,
               "pixel_step_x": step_x, "pixel_step_y": step_y, "camera_tan": (t * camera.aspect, t)}
    return {**{name: tuple(float(x) for x in value) for name, value in vectors.items()},
            "orthographic": camera.orthographic}


def set_camera_uniforms(program: moderngl.Program, camera: Camera) -> None:
    """Set those of ``camera_uniforms`` that ``program`` reads (a diffuse-only lighting
    program reads no view direction, the G-buffer pass no background ray)."""
    for name, value in camera_uniforms(camera).items():
        set_uniform(program, name, value, optional=True)
