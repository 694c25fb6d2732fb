"""A camera's intrinsics and poses in the conventions other tools load (docs/guide/datasets.md).

- **OpenGL / nerfstudio / instant-ngp**: camera-to-world 4x4 whose columns are the camera's
  x (right), y (up), z (backwards: the camera looks along -z) and its eye, in fsgl's world
  (+Y up). Intrinsics in continuous pixel coordinates: the image spans [0, w] x [0, h],
  pixel (i, j)'s centre is (i + 0.5, j + 0.5), so the principal point is (w/2, h/2).
- **OpenCV / BOP**: world-to-camera [R | t], camera x right, y down, z forward; K in
  OpenCV's pixel coordinates, where pixel (i, j)'s centre is (i, j): cx = w/2 - 0.5.

fsgl's camera is a pinhole with square pixels and the principal point at the image's
centre (docs/conventions.md 4): fx = fy = (h/2) / tan(fov_y/2).
"""

from __future__ import annotations

import math

import numpy as np

from fsgl.scene import Camera

MILLIMETRES_PER_UNIT = 1000.0  # BOP's poses and models are in mm; fsgl's scene units are metres (glTF's)


def focal_length(camera: Camera) -> float:
    """Pixels: the same along x and y (square pixels)."""
    return camera.height / 2.0 / math.tan(math.radians(camera.fov_y) / 2.0)


def field_of_view_x(camera: Camera) -> float:
    """The horizontal field of view, radians."""
    return 2.0 * math.atan(camera.width / 2.0 / focal_length(camera))


def camera_to_world_gl(camera: Camera) -> np.ndarray:
    """4x4 camera-to-world, OpenGL camera axes (x right, y up, z backwards)."""
    right, up, forward = camera.basis()
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, up, -forward, camera.eye
    return pose


def world_to_camera_cv(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """(R 3x3, t 3): x_camera = R x_world + t, OpenCV camera axes (x right, y down, z forward)."""
    right, up, forward = camera.basis()
    rotation = np.stack([right, -up, forward])
    return rotation, -rotation @ np.asarray(camera.eye, dtype=np.float64)


def opencv_matrix(camera: Camera) -> np.ndarray:
    """K, 3x3, OpenCV pixel coordinates (pixel centres at whole numbers)."""
    f = focal_length(camera)
    return np.array([[f, 0.0, camera.width / 2.0 - 0.5], [0.0, f, camera.height / 2.0 - 0.5], [0.0, 0.0, 1.0]])


def rigid_part(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R, S, t) with matrix[:3, :3] = R S, R a rotation (det +1) and t the translation: the
    polar decomposition, so that a pose stays rigid and the rest (scale, a mirror) goes
    into the model's vertices."""
    linear = np.asarray(matrix, dtype=np.float64)[:3, :3]
    u, _, vt = np.linalg.svd(linear)
    if np.linalg.det(u @ vt) < 0:  # a mirror: the nearest rotation, the flip left in S
        u[:, -1] = -u[:, -1]
    rotation = u @ vt
    return rotation, rotation.T @ linear, np.asarray(matrix, dtype=np.float64)[:3, 3].copy()


def model_to_camera_bop(camera: Camera, object_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """BOP's (cam_R_m2c 3x3, cam_t_m2c 3 in mm) of an object placed by ``object_matrix``,
    for its model in millimetres: its mesh through rigid_part's S, times MILLIMETRES_PER_UNIT."""
    view_rotation, view_translation = world_to_camera_cv(camera)
    rotation, _, translation = rigid_part(object_matrix)
    return view_rotation @ rotation, (view_rotation @ translation + view_translation) * MILLIMETRES_PER_UNIT
