"""A batch worker: its own GL context, a Renderer per scene, jobs rendered and encoded.

The same class runs in a local worker process (fsgl/batch/local.py) and in a Ray actor
(fsgl/batch/ray_backend.py). It writes nothing into the batch's folder: it hands back the
encoded files, and the batch's main process writes them (fsgl/batch/run.py), so a worker
killed at any moment leaves no partial output behind.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import tempfile
import time
import warnings
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fsgl.aovs import exr_channels
from fsgl.batch.jobs import MASKS_SUFFIX, Job, OutputOptions
from fsgl.batch.scenes import job_camera, load_batch_scene
from fsgl.arguments import given_environment
from fsgl.dataset.masks import frame_masks
from fsgl.errors import FsglError
from fsgl.gl import create_headless_context
from fsgl.image_io import write_image
from fsgl.model import is_model_file
from fsgl.renderer import Renderer
from fsgl.settings import RenderSettings
from fsgl.scene import Environment, Scene

# Renderers kept per worker (geometry, BVH, programs): the jobs of a scene go to the
# workers already on it (fsgl/batch/scheduler.py), so few are needed; more would only hold memory.
MAX_RENDERERS = 4


@dataclass(frozen=True)
class JobOutcome:
    """What a worker hands back for a job: its files (suffix -> bytes) or its error."""

    job_id: str
    seconds: float
    device: str
    worker: str
    files: dict[str, bytes] = field(default_factory=dict)
    checksums: dict[str, str] = field(default_factory=dict)
    error: str | None = None
    retryable: bool = False  # an unexpected error, not fsgl's verdict on the input
    warnings: tuple[str, ...] = ()


class RenderWorker:
    def __init__(self, outputs: OutputOptions, threads: int | None = None, scratch: Path | None = None) -> None:
        """``threads``: llvmpipe's share of the cores (LP_NUM_THREADS, unless already set).
        ``scratch``: the folder it encodes files in, made here and left to the caller to
        remove (the local pool's, which outlives a killed worker); None: a temporary one."""
        if threads is not None:
            os.environ.setdefault("LP_NUM_THREADS", str(threads))  # read when the driver loads
        self.outputs = outputs
        self.ctx = create_headless_context()
        self.device = str(self.ctx.info.get("GL_RENDERER", "unknown"))
        self.name = f"{socket.gethostname()}:{os.getpid()}"
        # By (scene file, up, ground): a model turned another way is another scene.
        self._scenes: OrderedDict[tuple[Path, str, bool], tuple[Scene, Renderer]] = OrderedDict()
        self._broken: dict[tuple[Path, str, bool], str] = {}  # scenes that failed to load: the same error again
        self._own_scratch = None if scratch is not None else tempfile.TemporaryDirectory(prefix="fsgl-batch-")
        self._scratch = scratch if scratch is not None else Path(self._own_scratch.name)
        self._scratch.mkdir(parents=True, exist_ok=True)

    def run(self, job: Job) -> JobOutcome:
        start = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                files = self._encode(*self._render(job))
                error, retryable = None, False
            except FsglError as exc:
                files, error, retryable = {}, str(exc), False
            except Exception as exc:  # noqa: BLE001 - reported as the job's error; the batch goes on
                files, error, retryable = {}, f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())}", True
        return JobOutcome(job.id, time.perf_counter() - start, self.device, self.name, files,
                          {suffix: hashlib.sha256(data).hexdigest() for suffix, data in files.items()},
                          error, retryable, tuple(dict.fromkeys(str(w.message) for w in caught)))

    def _render(self, job: Job) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any] | None]:
        """The job's image, the EXR channels of its AOVs (none if it asks for none) and a
        data set frame's masks record (else None)."""
        scene, renderer = self._renderer(job)
        renderer.set_environment(job_environment(scene.environment, job))
        camera = job.camera or job_camera(scene, job.scene, job.width, job.height, job.up, job.model_camera)
        settings = RenderSettings(job.sampler, job.spp, job.grid, job.seed, job.visibility, aa=job.aa,
                                  background=job.background)
        names = job.aovs if job.annotate is None else (*job.aovs, "object")  # the masks' source
        image, aovs = renderer.render_with_aovs(names, settings, camera=camera)
        masks = None
        if job.annotate is not None:
            seen = aovs["object"] if "object" in job.aovs else aovs.pop("object")
            masks = frame_masks(lambda only: seen if only is None else
                                renderer.aovs(["object"], camera, objects=only)["object"], job.annotate)
        return image, exr_channels(aovs), masks

    def _renderer(self, job: Job) -> tuple[Scene, Renderer]:
        key = (job.scene, job.up, job.ground)
        if key in self._scenes:
            self._scenes.move_to_end(key)
            return self._scenes[key]
        if key in self._broken:
            raise FsglError(self._broken[key])
        try:
            scene = load_batch_scene(job.scene, job.up, job.ground)  # the meshes too: a bad one fails here
        except FsglError as exc:
            self._broken[key] = str(exc)
            raise
        # Built under the job's map: the scene's own is not loaded only to be replaced.
        renderer = Renderer(scene.with_overrides(environment=job_environment(scene.environment, job)), self.ctx)
        self._scenes[key] = (scene, renderer)
        while len(self._scenes) > MAX_RENDERERS:
            self._scenes.popitem(last=False)[1][1].release()
        return scene, renderer

    def _encode(self, image: np.ndarray, channels: dict[str, np.ndarray],
                masks: dict[str, Any] | None) -> dict[str, bytes]:
        """The job's files as fsgl render writes them, by suffix (through a private folder);
        the AOV ``channels`` go into the EXR, the PNG is the colour alone; the masks record as JSON."""
        files = {}
        for suffix in self.outputs.suffixes:
            path = self._scratch / f"image{suffix}"
            write_image(path, image, self.outputs.exposure, channels if suffix == ".exr" else None)
            files[suffix] = path.read_bytes()
            path.unlink()
        if masks is not None:
            files[MASKS_SUFFIX] = json.dumps(masks, sort_keys=True).encode("utf-8")
        return files

    def close(self) -> None:
        for _, renderer in self._scenes.values():
            renderer.release()
        self._scenes.clear()
        self.ctx.release()
        if self._own_scratch is not None:
            self._own_scratch.cleanup()


def job_environment(scene_environment: Environment, job: Job) -> Environment:
    """The scene's environment with the job's map, rotation and scale, where it gives them,
    by `fsgl render --env --env-rotation --env-scale`'s rule (fsgl.arguments.given_environment):
    a map on a model comes at rotation 0 and scale 1, a scene file's keeps the file's."""
    return given_environment(scene_environment, is_model_file(job.scene), job.env, job.env_rotation, job.env_scale)
