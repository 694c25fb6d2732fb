"""The hemisphere around a shading normal: its orthonormal frame and the cosine warp of
primary samples; numpy twin of glsl/common/hemisphere.glsl."""

from __future__ import annotations

import numpy as np


def orthonormal_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent and bitangent of unit normals (..., 3) (Duff et al. 2017, branchless)."""
    n = np.asarray(n, dtype=np.float64)
    s = np.where(n[..., 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (s + n[..., 2])
    c = n[..., 0] * n[..., 1] * a
    t = np.stack([1.0 + s * n[..., 0] ** 2 * a, s * c, -s * n[..., 0]], axis=-1)
    b = np.stack([c, s + n[..., 1] ** 2 * a, -n[..., 1]], axis=-1)
    return t, b


def cosine_warp(u: np.ndarray) -> np.ndarray:
    """u in [0,1)^2 (..., 2) -> local directions (r cos φ, r sin φ, √(1 − u1)), r = √u1."""
    u = np.asarray(u, dtype=np.float64)
    r, phi = np.sqrt(u[..., 0]), 2.0 * np.pi * u[..., 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1.0 - u[..., 0]))], axis=-1)


def hemisphere_directions(normal: np.ndarray, u: np.ndarray) -> np.ndarray:
    """World directions of primary samples ``u`` (..., 2) around one unit ``normal``."""
    t, b = orthonormal_frame(np.asarray(normal, dtype=np.float64))
    local = cosine_warp(u)
    return local[..., :1] * t + local[..., 1:2] * b + local[..., 2:] * np.asarray(normal, dtype=np.float64)
