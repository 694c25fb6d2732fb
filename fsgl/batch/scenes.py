"""What a batch job's scene can be, and the functions that load it and place its camera.

A scene file (.toml, docs/conventions.md 5) or a model file (fsgl.model.MODEL_SUFFIXES),
made a scene as `fsgl render MODEL --up UP` makes it: stood on +Y, framed by the framing
rule, on a ground.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from fsgl.errors import FsglError
from fsgl.model import DEFAULT_UP, MODEL_SUFFIXES, load_scene, scene_from_model
from fsgl.scene import SCENE_SUFFIX, Camera, Scene

SCENE_SUFFIXES = (SCENE_SUFFIX, *MODEL_SUFFIXES)


def check_scene_file(path: Path) -> Path:
    """``path`` if a batch can render it, else a one-line FsglError (before any rendering)."""
    if path.suffix.lower() not in SCENE_SUFFIXES:
        raise FsglError(f"{path}: neither a scene file nor a model; fsgl batch renders "
                        f"{' '.join(SCENE_SUFFIXES)}")
    if not path.is_file():
        raise FsglError(f"scene file not found: {path}")
    return path


def load_batch_scene(path: Path, up: str = DEFAULT_UP, ground: bool = True) -> Scene:
    """The scene of ``path``; a model turned so that its axis ``up`` points along +Y, on a
    ground unless ``ground`` is False."""
    return load_scene(check_scene_file(path), up=up, ground=ground)


def job_camera(scene: Scene, path: Path, width: int | None, height: int | None,
               up: str = DEFAULT_UP, model_camera: int | str | None = None) -> Camera:
    """The camera of a job on ``scene`` (loaded from ``path`` with ``up``) at its image size:
    a scene file's own camera resized, a model's framed again (the framing depends on the
    aspect), or the model's own camera ``model_camera`` (a glTF's index or name)."""
    if path.suffix.lower() in MODEL_SUFFIXES and (width or height or model_camera is not None):
        return _model_camera(path, width, height, up, model_camera)
    return scene.with_overrides(width=width, height=height).camera


@lru_cache(maxsize=16)
def _model_camera(path: Path, width: int | None, height: int | None, up: str,
                  model_camera: int | str | None) -> Camera:
    return scene_from_model(path, width=width, height=height, up=up, camera=model_camera).camera
