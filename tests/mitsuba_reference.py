"""Reference renders with Mitsuba 3 (variant scalar_rgb) for tests that compare against fsgl.

Mitsuba's llvm variants crash on the test machines, so only ``scalar_rgb`` is used; keep
images tiny (a 48×36 render at 64 spp takes well under a second).

`stored_render` keeps the large ones (tests/test_reference_mitsuba.py: 128×96 at 1024 spp,
12 s each) under tests/golden/mitsuba/, each with a JSON of the fingerprint of the scene Mitsuba was
given (fsgl.export.mitsuba.mitsuba_scene_fingerprint), the Mitsuba version and the variant:
a render is taken from there only where all three are this run's, else Mitsuba renders
it again. ``FSGL_STORE_MITSUBA=1 pytest tests/test_reference_mitsuba.py`` stores them anew.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import mitsuba as mi
import numpy as np

from fsgl.atomic import write_atomically
from fsgl.export.mitsuba import mitsuba_scene_dict, mitsuba_scene_fingerprint
from fsgl.image_io import read_image, write_image
from fsgl.scene import Scene

VARIANT = "scalar_rgb"
STORED = Path(__file__).resolve().parent / "golden" / "mitsuba"
STORE_VARIABLE = "FSGL_STORE_MITSUBA"


def render_mitsuba(scene: Scene, spp: int, seed: int = 0) -> np.ndarray:
    """(H, W, 3) float32 linear radiance of ``scene`` rendered by Mitsuba's `direct`."""
    mi.set_variant(VARIANT)
    return render_loaded(mi.load_dict(mitsuba_scene_dict(scene, spp)), seed)


def render_loaded(mi_scene: "mi.Scene", seed: int = 0) -> np.ndarray:
    """(H, W, 3) float32 render of an already loaded Mitsuba scene (e.g. from mi.load_file)."""
    image = np.array(mi.render(mi_scene, seed=seed), dtype=np.float32)
    return np.ascontiguousarray(image[..., :3])


def stored_key(scene: Scene, spp: int) -> dict[str, str]:
    """What a stored render must have been made from to stand for Mitsuba's render now."""
    return {"fingerprint": mitsuba_scene_fingerprint(scene, spp), "mitsuba": mi.__version__, "variant": VARIANT}


def stored_keys() -> dict[str, dict[str, str]]:
    """The key of every stored render, by name (<name>.json beside <name>.exr)."""
    return {path.stem: json.loads(path.read_text(encoding="utf-8")) for path in STORED.glob("*.json")}


def stored_render(scene: Scene, spp: int, name: str) -> np.ndarray:
    """`render_mitsuba(scene, spp)` (seed 0), from tests/golden/mitsuba/<name>.exr where its
    key (<name>.json) is `stored_key`'s; stored there when FSGL_STORE_MITSUBA is set."""
    key, image_path = stored_key(scene, spp), STORED / f"{name}.exr"
    if stored_keys().get(name) == key and image_path.is_file():
        return read_image(image_path)[..., :3]
    image = render_mitsuba(scene, spp)
    if os.environ.get(STORE_VARIABLE):
        STORED.mkdir(parents=True, exist_ok=True)
        write_image(image_path, image)
        text = json.dumps(key, indent=2, sort_keys=True) + "\n"
        write_atomically(STORED / f"{name}.json", lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return image
