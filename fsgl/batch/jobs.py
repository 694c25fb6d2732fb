"""A batch job: one render's settings, its stable id, and the files it writes."""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fsgl.defaults import DEFAULT_AA, DEFAULT_VISIBILITY
from fsgl.model import DEFAULT_UP
from fsgl.scene import Camera
from fsgl.settings import BACKGROUNDS

# A name given in the spec (`[[job]] id = ...`) becomes a file name: plain characters only.
JOB_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,119}")
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
HASH_DIGITS = 8
MASKS_SUFFIX = ".masks.json"  # a data set frame's instance masks (fsgl/dataset/masks.py)


@dataclass(frozen=True)
class OutputOptions:
    """What every job of a batch writes: DIR/<id>.exr, and DIR/<id>.png at ``exposure`` if ``png``."""

    png: bool = False
    exposure: float = 0.0

    @property
    def suffixes(self) -> tuple[str, ...]:
        return (".exr", ".png") if self.png else (".exr",)


@dataclass(frozen=True)
class Job:
    """One render. ``env``, ``env_rotation`` and ``env_scale`` None: as `fsgl render` without
    --env, --env-rotation, --env-scale (a map on a model comes at rotation 0, scale 1);
    ``width`` and ``height`` None: the scene camera's. ``spp`` is resolved (the sampler's
    default filled in). ``up``: a model's up axis (fsgl.model.UP_ROTATIONS); a scene file's
    job keeps DEFAULT_UP."""

    scene: Path
    sampler: str
    spp: int
    seed: int
    grid: tuple[int, int]
    visibility: str = DEFAULT_VISIBILITY
    env: Path | None = None
    env_rotation: float | None = None
    width: int | None = None
    height: int | None = None
    name: str | None = None
    # The spec's folder: paths in the settings (and so the id) are relative to it, so a
    # project moved as a whole keeps its job ids.
    base_dir: Path = field(default=Path("."), compare=False)
    aovs: tuple[str, ...] = ()  # AOV channels of the job's EXR (fsgl/aovs.py); the PNG stays colour only
    env_scale: float | None = None
    up: str = DEFAULT_UP
    aa: int = DEFAULT_AA        # anti-aliasing's sub-pixel positions (Renderer.render(aa=...))
    # A data set's frame (fsgl/dataset): its camera (else the scene's, or a model's framing),
    # a model without its ground, and the objects whose masks it writes (DIR/<id>.masks.json).
    camera: Camera | None = None
    ground: bool = True
    annotate: tuple[int, ...] | None = None
    background: str = BACKGROUNDS[0]  # or "transparent": RGBA, no sky, no backdrop (fsgl.settings)
    model_camera: int | str | None = None  # a glTF model's own camera, by index or name (render --camera)

    def settings(self) -> dict[str, Any]:
        """The settings as JSON values: the manifest records them, the id hashes them."""
        settings = {"scene": self._relative(self.scene), "env": self._relative(self.env),
                    "env_rotation": self.env_rotation, "sampler": self.sampler, "spp": self.spp,
                    "seed": self.seed, "width": self.width, "height": self.height,
                    "visibility": self.visibility, "grid": f"{self.grid[0]}x{self.grid[1]}"}
        # Each only where given: the ids of jobs without them stay what they were.
        if self.aovs:
            settings["aovs"] = list(self.aovs)
        if self.env_scale is not None:
            settings["env_scale"] = self.env_scale
        if self.up != DEFAULT_UP:
            settings["up"] = self.up
        if self.aa != DEFAULT_AA:  # likewise: the default keeps the ids
            settings["aa"] = self.aa
        if self.camera is not None:
            settings["camera"] = self.camera.as_dict()
        if not self.ground:
            settings["ground"] = False
        if self.annotate is not None:
            settings["annotate"] = list(self.annotate)
        if self.background != BACKGROUNDS[0]:
            settings["background"] = self.background
        if self.model_camera is not None:
            settings["model_camera"] = self.model_camera
        return settings

    @property
    def id(self) -> str:
        """The spec's name for the job, else its settings in short and a hash of all of them."""
        if self.name is not None:
            return self.name
        digest = hashlib.sha256(json.dumps(self.settings(), sort_keys=True).encode()).hexdigest()
        parts = [self.scene.stem]
        if self.env is not None:
            parts.append(self.env.stem)
        if self.env_rotation is not None:
            parts.append(f"r{self.env_rotation:g}")
        if self.env_scale is not None:
            parts.append(f"x{self.env_scale:g}")
        if self.up != DEFAULT_UP:
            parts.append(f"up{self.up}")
        parts += [self.sampler, f"m{self.spp}", f"s{self.seed}"]
        if self.width is not None or self.height is not None:
            parts.append(f"{self.width}x{self.height}" if self.width and self.height
                         else f"w{self.width}" if self.width else f"h{self.height}")
        if self.visibility != DEFAULT_VISIBILITY:
            parts.append(self.visibility)
        if self.background != BACKGROUNDS[0]:
            parts.append(self.background)
        if self.model_camera is not None:
            parts.append(f"cam{self.model_camera}")
        return "-".join(_UNSAFE.sub("_", part)[:40] for part in parts) + "-" + digest[:HASH_DIGITS]

    def suffixes(self, outputs: OutputOptions) -> tuple[str, ...]:
        """What the job writes: the batch's images, and a data set frame's masks."""
        return outputs.suffixes + ((MASKS_SUFFIX,) if self.annotate is not None else ())

    def file_names(self, outputs: OutputOptions) -> list[str]:
        return [self.id + suffix for suffix in self.suffixes(outputs)]

    def _relative(self, path: Path | None) -> str | None:
        return None if path is None else Path(os.path.relpath(path, self.base_dir)).as_posix()
