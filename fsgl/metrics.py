"""Image error metrics, with the definitions the issues and tests quote.

HDR-FLIP (``flip``) needs flip-evaluator, of the optional `compare` extra: imported when
first used, so that the rest works without it.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from fsgl.envmap import luminance
from fsgl.errors import FsglError

RELATIVE_MSE_EPSILON = 0.01


def _relative_squared(image: np.ndarray, reference: np.ndarray, epsilon: float) -> np.ndarray:
    """Per pixel and channel (x − r)² / (r² + ε)."""
    x, r = np.asarray(image, np.float64), np.asarray(reference, np.float64)
    return (x - r) ** 2 / (r ** 2 + epsilon)


def relative_mse(image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None,
                 epsilon: float = RELATIVE_MSE_EPSILON) -> float:
    """Per channel (x − r)² / (r² + ε), averaged over channels and (masked) pixels."""
    err = _relative_squared(image, reference, epsilon)
    return float(err[mask].mean() if mask is not None else err.mean())


def relative_squared_error(image: np.ndarray, reference: np.ndarray,
                           epsilon: float = RELATIVE_MSE_EPSILON) -> np.ndarray:
    """Per-pixel (H, W) (x − r)² / (r² + ε), averaged over channels: its mean is relative_mse."""
    return _relative_squared(image, reference, epsilon).mean(axis=-1)


def mean_ratio(image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Σx / Σr over (masked) pixels and channels: 1 means no systematic bias."""
    x, r = np.asarray(image, np.float64), np.asarray(reference, np.float64)
    if mask is not None:
        x, r = x[mask], r[mask]
    return float(x.sum() / r.sum())


def changed_fraction(image: np.ndarray, reference: np.ndarray, threshold: float = 0.05) -> float:
    """The fraction of pixels whose luminance differs from the reference's by more than
    ``threshold`` of it (a shadow that moved or changed depth). Pixels darker than 1% of
    the mean count against 1% of the mean, so black stays black without 0/0."""
    weights = np.array([0.2126, 0.7152, 0.0722])
    x, r = np.asarray(image, np.float64) @ weights, np.asarray(reference, np.float64) @ weights
    floor = 0.01 * max(float(r.mean()), 1e-30)
    return float(np.mean(np.abs(x - r) > threshold * np.maximum(r, floor)))


def rmse(image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None) -> float:
    err = (np.asarray(image, np.float64) - np.asarray(reference, np.float64)) ** 2
    return float(np.sqrt(err[mask].mean() if mask is not None else err.mean()))


def interior_mask(covered: np.ndarray, view_depth: np.ndarray, normals: np.ndarray,
                  depth_jump: float = 0.02, min_cos: float = 0.95) -> np.ndarray:
    """Covered pixels away from silhouettes and creases: every 3×3 neighbour is covered,
    at a view depth within ``depth_jump`` (relative) and with a similar normal."""
    h, w = covered.shape
    keep = covered.copy()
    pad_cov = np.pad(covered, 1)
    pad_depth = np.pad(view_depth, 1, mode="edge")
    pad_n = np.pad(normals, ((1, 1), (1, 1), (0, 0)), mode="edge")
    for dy in range(3):
        for dx in range(3):
            cov = pad_cov[dy:dy + h, dx:dx + w]
            depth = pad_depth[dy:dy + h, dx:dx + w]
            n = pad_n[dy:dy + h, dx:dx + w]
            keep &= cov & (np.abs(depth - view_depth) <= depth_jump * view_depth)
            keep &= (n * normals).sum(axis=-1) >= min_cos
    return keep


def flip_parameters(reference: np.ndarray) -> dict[str, float]:
    """HDR-FLIP settings for one reference; {} lets FLIP choose them (from the reference alone,
    so all images compared with one reference are judged at the same exposures).

    FLIP derives its exposure range from the reference's median and maximum luminance and
    aborts the whole process (C++ exit) when they are equal (a constant or black image);
    then one fixed exposure that maps the maximum to 1 is given instead."""
    y = luminance(np.maximum(reference, 0.0)).ravel()
    y_max, y_median = float(y.max()), float(np.median(y))
    if y_max > y_median * (1.0 + 1e-4):
        return {}
    exposure = -math.log2(y_max) if y_max > 0.0 else 0.0
    return {"startExposure": exposure, "stopExposure": exposure}


def _flip_evaluator() -> ModuleType:
    try:
        import flip_evaluator
    except ImportError:
        raise FsglError("FLIP needs the Python module flip_evaluator: "
                        "pip install 'fsgl[compare]' (flip-evaluator, matplotlib)") from None
    return flip_evaluator


def _flip_input(image: np.ndarray) -> np.ndarray:
    """What FLIP's C++ side takes: contiguous float32, HDR values >= 0."""
    return np.ascontiguousarray(np.maximum(image, 0.0), dtype=np.float32)


def flip(image: np.ndarray, reference: np.ndarray, parameters: dict[str, float]) -> tuple[np.ndarray, float]:
    """Per-pixel HDR-FLIP map (H, W) and its mean.

    ``flip_evaluator.evaluate(reference, test, "HDR", applyMagma=False, parameters=...)``
    (flip-evaluator 1.x): linear RGB inputs, default 67 pixels per degree, ACES tone mapper,
    exposures from the reference (see flip_parameters)."""
    error_map, mean, _ = _flip_evaluator().evaluate(_flip_input(reference), _flip_input(image), "HDR",
                                                    applyMagma=False, parameters=dict(parameters))
    return np.asarray(error_map, np.float32).reshape(reference.shape[:2]), float(mean)
