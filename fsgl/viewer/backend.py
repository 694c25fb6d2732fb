"""Where the viewer's frames are rendered: ``fsgl.renderer.Renderer``, the renderer of
``fsgl render``, either in a worker process (the default) or inline on the window's
context between events (``--inline``).

Why a process: moderngl holds Python's GIL during GL calls, and on llvmpipe a frame's
read-back waits for the whole frame (an fs frame at 512x384 takes ~10 s), so a render
thread would freeze the window just as an inline render does (measured: a 1.3 s gap in
the event loop for one 256x192 fs frame in a thread). The worker process renders on a
headless EGL context exactly as ``fsgl render`` does and sends each frame back as a
float32 array; the window stays responsive while it works. Inline rendering has no
second process and no copies, which suits a GPU where frames take milliseconds; the
window then reacts between frames only.

Both take one job at a time; a job is one frame of each of its samplers. A frame can be
abandoned: a single draw cannot be interrupted, so a job may ask for its lighting passes
in bands of rows (``FrameJob.rows_per_draw``, ``RenderHooks(rows_per_draw=...)``);
between two bands the worker reads its messages and drops the frame on a ``CancelJob``
(``ProcessBackend.cancel``), the inline backend calls the viewer's ``between_draws``,
which raises ``FrameCancelled``. An abandoned frame comes back as a result with
``cancelled`` set and no images.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
import traceback
import warnings
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any, Callable

import moderngl
import numpy as np

from fsgl.defaults import DEFAULT_AA
from fsgl.errors import FsglError
from fsgl.render_hooks import RenderHooks
from fsgl.scene import Camera, Scene
from fsgl.settings import RenderSettings

WORKER_EXIT_WAIT_S = 2.0  # on close, how long the worker may finish its frame before it is ended


@dataclass(frozen=True)
class FrameJob:
    job_id: int
    samplers: tuple[str, ...]
    spp: int
    grid: tuple[int, int]
    seed: int
    visibility: str
    camera: Camera
    frame: int
    rows_per_draw: int | None = None   # bands of the lighting passes; None: one draw each
    aa: int = DEFAULT_AA               # anti-aliasing's sub-pixel positions: frames move through them


@dataclass
class FrameResult:
    job_id: int
    images: dict[str, np.ndarray]
    seconds: dict[str, float]     # render time per sampler
    error: str | None = None      # an FsglError's message: the job's settings cannot render
    cancelled: bool = False       # abandoned between two bands: no images


@dataclass(frozen=True)
class CancelJob:
    """To the worker: abandon job ``job_id`` at its next band (ignored once it is done)."""

    job_id: int


class FrameCancelled(Exception):
    """Raised between two bands of a frame to abandon it."""


def render_job(renderer: Any, job: FrameJob, between_draws: Callable[[], None] | None = None) -> FrameResult:
    images: dict[str, np.ndarray] = {}
    seconds: dict[str, float] = {}
    try:
        for sampler in job.samplers:
            start = time.perf_counter()
            # Pixel centres for every sampler: the frames themselves move over the pixel.
            settings = RenderSettings(sampler, job.spp, job.grid, job.seed, job.visibility, pixel_filter="center",
                                      aa=job.aa, frame=job.frame)
            hooks = RenderHooks(rows_per_draw=job.rows_per_draw, between_draws=between_draws)
            images[sampler] = renderer.render(settings, camera=job.camera, hooks=hooks)
            seconds[sampler] = time.perf_counter() - start
    except FsglError as exc:
        return FrameResult(job.job_id, {}, seconds, str(exc))
    except FrameCancelled:
        return FrameResult(job.job_id, {}, seconds, cancelled=True)
    return FrameResult(job.job_id, images, seconds)


class InlineBackend:
    """Renders on the caller's context, synchronously, when polled; ``between_draws`` runs
    between the bands of a frame (it may raise FrameCancelled)."""

    def __init__(self, scene: Scene, ctx: moderngl.Context,
                 between_draws: Callable[[], None] | None = None) -> None:
        from fsgl.renderer import Renderer

        self.ctx = ctx
        self.between_draws = between_draws
        self.renderer = Renderer(scene, ctx)
        self.gl_renderer = str(ctx.info.get("GL_RENDERER", ""))
        self._job: FrameJob | None = None

    @property
    def busy(self) -> bool:
        return self._job is not None

    def submit(self, job: FrameJob) -> None:
        assert self._job is None, "one job at a time"
        self._job = job

    def cancel(self) -> None:
        """Drop the job not yet rendered (one that renders is stopped by between_draws)."""
        self._job = None

    def poll(self, timeout: float = 0.0) -> FrameResult | None:
        job, self._job = self._job, None
        if job is None:
            return None
        try:
            return render_job(self.renderer, job, self.between_draws)
        finally:
            # The renderer leaves its released target as moderngl's bound framebuffer, which
            # moderngl binds again after creating one (a window grab's): GL_INVALID_OPERATION.
            self.ctx.screen.use()

    def close(self) -> None:
        self.renderer.release()


class ProcessBackend:
    """Renders in a worker process (spawned: no GL or glfw state is inherited)."""

    def __init__(self, scene: Scene, gl: str | None = None, device: int | None = None) -> None:
        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_worker, args=(child, scene, gl, device), name="fsgl-view-render",
                                        daemon=True)
        self._process.start()
        child.close()
        self._busy = False
        self._job_id: int | None = None
        self._cancel_sent = False
        self.gl_renderer = ""
        self._ready = False

    def wait_ready(self) -> None:
        """Block until the worker has built its Renderer; its FsglError as ours."""
        while not self._ready:
            self._receive(None)

    @property
    def busy(self) -> bool:
        return self._busy

    def submit(self, job: FrameJob) -> None:
        assert not self._busy, "one job at a time"
        self._conn.send(job)
        self._busy, self._job_id, self._cancel_sent = True, job.job_id, False

    def cancel(self) -> None:
        """Ask the worker to abandon the job in flight at its next band; its result, cancelled
        or (if it was finishing) complete, still comes back through poll."""
        if self._busy and not self._cancel_sent:
            self._conn.send(CancelJob(self._job_id))
            self._cancel_sent = True

    def poll(self, timeout: float = 0.0) -> FrameResult | None:
        return self._receive(timeout)

    def _receive(self, timeout: float | None) -> FrameResult | None:
        try:
            if not self._conn.poll(timeout):
                return None
            kind, payload = self._conn.recv()
        except (EOFError, OSError):
            raise FsglError(f"the render process ended unexpectedly (exit status {self._process.exitcode})") from None
        if kind == "ready":
            self._ready, self.gl_renderer = True, payload
            return None
        if kind == "fsgl-error":  # building the Renderer failed: the scene cannot render
            raise FsglError(payload)
        if kind == "crash":
            raise RuntimeError(f"the render process failed:\n{payload}")
        self._busy = False
        return payload

    def close(self) -> None:
        if self._process.is_alive():
            try:
                self._conn.send(None)
            except OSError:
                pass
            self._process.join(WORKER_EXIT_WAIT_S)
        if self._process.is_alive():  # still in a long frame: nothing is written, end it
            self._process.terminate()
            self._process.join()
        self._conn.close()


def _worker(conn: Connection, scene: Scene, gl: str | None, device: int | None) -> None:
    """The render process: a headless context (``gl``, ``device``: see
    fsgl.gl.create_headless_context) and a Renderer, then jobs until None."""
    warnings.showwarning = _one_line_warning
    try:
        from fsgl.gl import create_headless_context
        from fsgl.renderer import Renderer

        try:
            ctx = create_headless_context(gl, device)
            renderer = Renderer(scene, ctx)
        except FsglError as exc:
            conn.send(("fsgl-error", str(exc)))
            return
        conn.send(("ready", str(ctx.info.get("GL_RENDERER", ""))))
        try:
            inbox = _Inbox(conn)
            while (job := inbox.next_job()) is not None:
                result = render_job(renderer, job, inbox.check_for(job))
                if not inbox.closing:
                    conn.send(("result", result))
        finally:
            renderer.release()
            ctx.release()
    except (KeyboardInterrupt, EOFError, BrokenPipeError):
        pass  # Ctrl-C reaches the whole process group; the viewer reports it
    except Exception:
        try:
            conn.send(("crash", traceback.format_exc()))
        except OSError:
            pass
    finally:
        conn.close()


class _Inbox:
    """The worker's messages: a FrameJob, a CancelJob, or None (close: also abandons the
    frame in flight, so that closing the window does not wait for it)."""

    def __init__(self, conn: Connection) -> None:
        self.conn = conn
        self.closing = False

    def next_job(self) -> FrameJob | None:
        while not self.closing:
            message = self.conn.recv()
            if message is None:
                self.closing = True
            elif isinstance(message, FrameJob):
                return message
            # else a CancelJob that came after its job was done
        return None

    def check_for(self, job: FrameJob) -> Callable[[], None]:
        """Between two bands of ``job``: raise FrameCancelled if it is cancelled or we close."""
        def check() -> None:
            while self.conn.poll():
                message = self.conn.recv()
                if message is None:
                    self.closing = True
                    raise FrameCancelled
                if isinstance(message, CancelJob) and message.job_id == job.job_id:
                    raise FrameCancelled
        return check


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    sys.stderr.write(f"fsgl: warning: {message}\n")
