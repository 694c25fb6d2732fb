"""Reference renders with Mitsuba 3 (variant scalar_rgb) for tests that compare against fsgl.

Mitsuba's llvm variants crash on the test machines, so only ``scalar_rgb`` is used; keep
images tiny (a 48×36 render at 64 spp takes well under a second).
"""

from __future__ import annotations

import mitsuba as mi
import numpy as np

from fsgl.export.mitsuba import mitsuba_scene_dict
from fsgl.scene import Scene

VARIANT = "scalar_rgb"


def render_mitsuba(scene: Scene, spp: int, seed: int = 0) -> np.ndarray:
    """(H, W, 3) float32 linear radiance of ``scene`` rendered by Mitsuba's `direct`."""
    mi.set_variant(VARIANT)
    return render_loaded(mi.load_dict(mitsuba_scene_dict(scene, spp)), seed)


def render_loaded(mi_scene: "mi.Scene", seed: int = 0) -> np.ndarray:
    """(H, W, 3) float32 render of an already loaded Mitsuba scene (e.g. from mi.load_file)."""
    image = np.array(mi.render(mi_scene, seed=seed), dtype=np.float32)
    return np.ascontiguousarray(image[..., :3])
