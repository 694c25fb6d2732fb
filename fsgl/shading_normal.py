"""The two-sided shading normal of the G-buffer (numpy twin of glsl/gbuffer/shading_normal.glsl).

The side is chosen once, from the geometric normal n_g (toward the eye); the interpolated
vertex normal is turned into n_g's hemisphere (pbrt-v4's FaceForward), bent by the least
amount to a cosine of at least ``MIN_COS`` with n_g, and replaced by n_g where it is near
zero or not finite (docs/conventions.md 5). Float32 throughout, as in the shader.
"""

from __future__ import annotations

import numpy as np

from fsgl.shared_constants import SHADING_NORMAL_MIN_COS

MIN_COS = np.float32(SHADING_NORMAL_MIN_COS)  # fsgl/shared_constants.py


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(-1, keepdims=True)


def _normalize(v: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return v / np.sqrt(_dot(v, v))


def facing_geometric(ng: np.ndarray, to_eye: np.ndarray) -> np.ndarray:
    """(..., 3) the geometric normals on the eye's side."""
    ng = np.asarray(ng, np.float32)
    return np.where(_dot(ng, np.asarray(to_eye, np.float32)) < 0, -ng, ng)


def shading_normal(n: np.ndarray, ng: np.ndarray, to_eye: np.ndarray) -> np.ndarray:
    """(..., 3) unit shading normals for interpolated normals ``n`` and eye-facing unit
    geometric normals ``ng`` (0 for a degenerate triangle: ``n`` toward the eye instead)."""
    n, ng, to_eye = (np.asarray(a, np.float32) for a in (n, ng, to_eye))
    with np.errstate(over="ignore", invalid="ignore"):
        len2 = _dot(n, n)
        usable = (len2 > 1e-12) & (len2 < 1e30)
        unit = np.where(usable, n / np.sqrt(np.where(usable, len2, 1)), ng)
        c = _dot(unit, ng)
        unit = np.where(c < 0, -unit, unit)
        c = np.abs(c)
        bent = _normalize(unit + (MIN_COS - c) * ng)
        result = np.where(c < MIN_COS, bent, unit)
        degenerate = _dot(ng, ng) == 0
        alone = np.where(usable, facing_geometric(unit, to_eye), _normalize(to_eye))
        return np.where(degenerate, alone, result).astype(np.float32)
