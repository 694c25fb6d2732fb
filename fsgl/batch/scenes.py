"""What a batch job's scene can be, and the one function that loads it.

Today a scene file (.toml, docs/conventions.md 5). Model files (.obj, .ply, ...) are to
join through ``scene_from_model``: only this module changes then.
"""

from __future__ import annotations

from pathlib import Path

from fsgl.errors import FsglError
from fsgl.scene import Scene, load_scene

SCENE_SUFFIXES = (".toml",)


def check_scene_file(path: Path) -> Path:
    """``path`` if a batch can render it, else a one-line FsglError (before any rendering)."""
    if path.suffix.lower() not in SCENE_SUFFIXES:
        raise FsglError(f"{path}: not a scene file; fsgl batch renders scene files "
                        f"({', '.join(SCENE_SUFFIXES)})")
    if not path.is_file():
        raise FsglError(f"scene file not found: {path}")
    return path


def load_batch_scene(path: Path) -> Scene:
    return load_scene(check_scene_file(path))
