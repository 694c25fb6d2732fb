"""The GGX (Trowbridge-Reitz) microfacet distribution, isotropic, in the local frame
(normal +z); numpy twin of glsl/materials/ggx.glsl.

Smith shadowing is separable, G = G1(wo) G1(wi), as Mitsuba 3's microfacet and the glTF
specification's V_GGX have it; sampling draws the visible normals (Heitz 2018), so that
the pdf of a reflected direction is G1(wo) D(h) / (4 cos_o).
"""

from __future__ import annotations

import numpy as np


def ndf(cos_h: np.ndarray, alpha: float) -> np.ndarray:
    """D(h) for cos_h = h·n."""
    a2 = alpha * alpha
    c2 = np.square(cos_h)
    denominator = c2 * (a2 - 1.0) + 1.0
    return np.where(cos_h > 0.0, a2 / (np.pi * denominator * denominator), 0.0)


def smith_g1(cos_w: np.ndarray, alpha: float) -> np.ndarray:
    """G1(w) = 2 cos / (cos + sqrt(alpha² + (1 - alpha²) cos²)) for cos = w·n > 0, else 0."""
    a2 = alpha * alpha
    c = np.maximum(cos_w, 0.0)
    root = np.sqrt(a2 + (1.0 - a2) * c * c)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cos_w > 0.0, 2.0 * c / (c + root), 0.0)


def visible_frame(wo: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The view direction in the stretched (alpha = 1) configuration and an orthonormal
    frame (t1, t2) across it: where visible-normal sampling works."""
    wo = np.asarray(wo, np.float64)
    vh = np.array([alpha * wo[0], alpha * wo[1], wo[2]])
    vh /= np.linalg.norm(vh)
    length2 = vh[0] ** 2 + vh[1] ** 2
    t1 = np.array([-vh[1], vh[0], 0.0]) / np.sqrt(length2) if length2 > 0.0 else np.array([1.0, 0.0, 0.0])
    return vh, t1, np.cross(vh, t1)


def sample_visible_normal(wo: np.ndarray, u: np.ndarray, alpha: float) -> np.ndarray:
    """Microfacet normals (K, 3) with the density of the normals visible from local ``wo``
    (3,) (cos_o > 0), for primary samples ``u`` (K, 2) (Heitz 2018, "Sampling the GGX
    distribution of visible normals")."""
    vh, t1, t2 = visible_frame(wo, alpha)
    u = np.asarray(u, np.float64)
    r = np.sqrt(u[:, 0])
    phi = 2.0 * np.pi * u[:, 1]
    p1 = r * np.cos(phi)
    p2 = r * np.sin(phi)
    s = 0.5 * (1.0 + vh[2])
    p2 = (1.0 - s) * np.sqrt(np.maximum(0.0, 1.0 - p1 * p1)) + s * p2
    p3 = np.sqrt(np.maximum(0.0, 1.0 - p1 * p1 - p2 * p2))
    nh = p1[:, None] * t1 + p2[:, None] * t2 + p3[:, None] * vh
    ne = np.stack([alpha * nh[:, 0], alpha * nh[:, 1], np.maximum(0.0, nh[:, 2])], axis=1)
    return ne / np.linalg.norm(ne, axis=1, keepdims=True)


def reflect(wo: np.ndarray, h: np.ndarray) -> np.ndarray:
    """wo (3,) mirrored about normals h (K, 3)."""
    return 2.0 * (h @ wo)[:, None] * h - wo


def half_vector(wo: np.ndarray, wi: np.ndarray) -> np.ndarray:
    """Unit half vectors of local wo (3,) and wi (K, 3); +z for wi = -wo."""
    h = wi + wo
    length = np.linalg.norm(h, axis=1, keepdims=True)
    return np.where(length > 0.0, h / np.where(length > 0.0, length, 1.0), np.array([0.0, 0.0, 1.0]))


def reflection_pdf(cos_o: float, cos_h: np.ndarray, alpha: float) -> np.ndarray:
    """The solid-angle density of a reflection drawn through sample_visible_normal:
    G1(wo) D(h) / (4 cos_o)."""
    return smith_g1(np.float64(cos_o), alpha) * ndf(cos_h, alpha) / (4.0 * cos_o)


def visible_normal_primary(wo: np.ndarray, h: np.ndarray, alpha: float) -> np.ndarray:
    """(K, 2) the primary samples u that sample_visible_normal maps to microfacet normals
    ``h`` (K, 3) seen from local ``wo`` (3,): its inverse, for normals visible from wo."""
    vh, t1, t2 = visible_frame(wo, alpha)
    h = np.asarray(h, np.float64)
    nh = np.stack([h[:, 0] / alpha, h[:, 1] / alpha, h[:, 2]], axis=1)  # the stretch undone
    nh /= np.linalg.norm(nh, axis=1, keepdims=True)
    p1 = nh @ t1
    s = 0.5 * (1.0 + vh[2])
    p2 = (nh @ t2 - (1.0 - s) * np.sqrt(np.maximum(0.0, 1.0 - p1 * p1))) / s
    u1 = np.clip(p1 * p1 + p2 * p2, 0.0, 1.0)
    u2 = np.mod(np.arctan2(p2, p1) / (2.0 * np.pi), 1.0)
    return np.stack([u1, u2], axis=1)
