"""Image error metrics, with the definitions the issues and tests quote."""

from __future__ import annotations

import numpy as np

RELATIVE_MSE_EPSILON = 0.01


def relative_mse(image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None,
                 epsilon: float = RELATIVE_MSE_EPSILON) -> float:
    """Per channel (x − r)² / (r² + ε), averaged over channels and (masked) pixels."""
    x, r = np.asarray(image, np.float64), np.asarray(reference, np.float64)
    err = (x - r) ** 2 / (r ** 2 + epsilon)
    return float(err[mask].mean() if mask is not None else err.mean())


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
