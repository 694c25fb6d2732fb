"""``fsgl view``: the interactive window.

    from fsgl.viewer import Viewer, ViewerOptions
    status = Viewer(ViewerOptions(scene, sampler="fs")).run()

The window shows the mean of the frames rendered so far for the current settings
(fsgl.viewer.state); a frame is ``Renderer.render(..., frame=k)`` of the renderer that
``fsgl render`` uses, in a worker process or inline (fsgl.viewer.backend). Keys are in
fsgl.viewer.keys; ``--script`` (fsgl.viewer.script) drives the same callbacks.

Render size: the window's framebuffer times ``scale`` (default: 0.5 on a software
renderer such as llvmpipe, where a 512x384 fs frame takes ~10 s, else 1), so resizing the
window changes the render size and restarts the accumulation. While an orbit or pan drag
goes on (the button held after the cursor moved), frames render at ``scale`` times
``drag_scale`` (default 1/4), and at full scale again from its release.

A frame in flight whose settings or camera changed is cancelled: on a software renderer
its lighting passes run in bands of rows of about BAND_S each (sized from the last frame's
time per pixel at the same settings), and the backend drops the frame between two bands
(fsgl.viewer.backend), so an input waits for one band, not for the rest of the frame.
"""

from __future__ import annotations

import json
import sys
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path

import glfw
import moderngl
import numpy as np

from fsgl.atomic import check_writable_folder, write_atomically
from fsgl.defaults import (DEFAULT_AA, DEFAULT_DRAG_SCALE, DEFAULT_GRID, DEFAULT_SAMPLER, DEFAULT_SEED, DEFAULT_SPP,
                           DEFAULT_VISIBILITY)
from fsgl.errors import FsglError
from fsgl.gl import ShaderLoader
from fsgl.gl.window import Window
from fsgl.scene import Scene
from fsgl.settings import check_aa, check_grid, check_spp
from fsgl.viewer.backend import FrameCancelled, FrameJob, FrameResult, InlineBackend, ProcessBackend
from fsgl.viewer.display import ImageDisplay
from fsgl.viewer.keys import binding_for, help_rows
from fsgl.viewer.overlay import OPAQUE_BOX, RED, WHITE, TextOverlay
from fsgl.viewer.script import Command, ScriptRunner
from fsgl.viewer.state import Accumulation, OrbitCamera, RenderKey, ViewerState
from fsgl.visibility import check_visibility

SOFTWARE_SCALE = 0.5      # default render scale on a software renderer (llvmpipe)
# Bands of a frame on a software renderer: how long a cancel may wait. Each band costs
# ~10-20 ms more on llvmpipe (2 cores: a brdf frame in bands of 0.1 s took 18% longer).
BAND_S = 0.25
MIN_BAND_PIXELS = 4096    # also before a frame at the settings was timed (fs ~0.4 s, dither ~0.5 s)
DEFAULT_MAX_FRAMES = 1024
DIVIDER_GRAB_PX = 6       # a left press this close to the divider drags it
NOTICE_S = 4.0            # how long a refused key's notice stays on screen
BUSY_WAIT_S = 0.02        # event wait while a frame renders (worker) or a script runs
IDLE_WAIT_S = 0.25        # event wait when nothing renders
REPEATABLE = ("change_exposure", "move_divider")  # actions a held key repeats


@dataclass
class ViewerOptions:
    scene: Scene
    sampler: str = DEFAULT_SAMPLER
    split_sampler: str = "brdf"     # the noisy baseline, beside the sampler shown
    split: bool = False
    spp: int = DEFAULT_SPP          # M, the same for every sampler (reference included)
    grid: tuple[int, int] = DEFAULT_GRID
    seed: int = DEFAULT_SEED
    visibility: str = DEFAULT_VISIBILITY
    aa: int = DEFAULT_AA            # anti-aliasing's sub-pixel positions (Renderer.render(aa=...))
    exposure: float = 0.0
    scale: float | None = None      # render size / framebuffer size; None: see module doc
    drag_scale: float = DEFAULT_DRAG_SCALE  # times scale while an orbit or pan drag goes on
    max_frames: int = DEFAULT_MAX_FRAMES
    script: list[Command] | None = None
    screenshot_dir: Path = Path(".")
    inline: bool = False            # render on the window's context, between events
    gl: str | None = None           # the worker's headless context: fsgl.gl.create_headless_context
    device: int | None = None
    visible: bool = True
    title: str = "fsgl view"


def _cost_key(key: RenderKey, sampler: str) -> tuple:
    """What a frame's time per pixel depends on (not the camera)."""
    return sampler, key.visibility, key.spp, key.grid


@dataclass(frozen=True)
class Screenshot:
    exr: Path
    png: Path
    sampler: str
    key: RenderKey
    frames: int
    exposure: float
    aa: int = DEFAULT_AA

    def settings(self) -> dict:
        """What reproduces the image: the mean over frames 0..frames-1 of
        ``Renderer(scene).render(sampler, spp, grid, seed, camera=Camera(**camera),
        visibility=visibility, frame=k, aa=aa)``. Floats are exact (JSON keeps float64)."""
        k, c = self.key, self.key.camera
        return {"sampler": self.sampler, "spp": k.spp, "grid": list(k.grid), "seed": k.seed,
                "visibility": k.visibility, "aa": self.aa, "frames": self.frames, "exposure": self.exposure,
                "camera": c.as_dict(),
                "exr": self.exr.name, "png": self.png.name}


@dataclass
class _Drag:
    mode: str      # "orbit", "pan" or "divider"
    button: int


@dataclass
class Viewer:
    options: ViewerOptions
    screenshots: list[Screenshot] = field(default_factory=list)
    gl_errors: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        o = self.options
        check_spp(o.spp)
        check_grid(tuple(o.grid))
        check_visibility(o.visibility)
        check_aa(o.aa)
        if o.scale is not None and not 0.0 < o.scale <= 4.0:
            raise FsglError(f"--scale must be above 0 and at most 4, got {o.scale}")
        if not 0.0 < o.drag_scale <= 1.0:
            raise FsglError(f"--drag-scale must be above 0 and at most 1, got {o.drag_scale}")
        if o.max_frames < 1:
            raise FsglError(f"--max-frames must be at least 1, got {o.max_frames}")
        check_writable_folder(Path(o.screenshot_dir) / "fsgl.exr")
        self.state = ViewerState(OrbitCamera(o.scene.camera), sampler=o.sampler, split_sampler=o.split_sampler,
                                 split=o.split, visibility=o.visibility, spp=o.spp, grid=tuple(o.grid),
                                 seed=o.seed, exposure=o.exposure)
        self.state.set_sampler(o.sampler)
        self.state.set_split_sampler(o.split_sampler)
        self.accumulation = Accumulation()
        self.quitting = False
        self._error: tuple[RenderKey, str] | None = None   # a render error, for its settings
        self.cursor = (0.0, 0.0)
        self.window_size = (o.scene.camera.width, o.scene.camera.height)
        self.framebuffer = self.window_size
        self.scale = o.scale
        self._drag: _Drag | None = None
        self._camera_dragged = False  # an orbit or pan drag has moved: frames at drag_scale
        self.software = False         # a software renderer: frames in bands (set by run)
        self._pixel_seconds: dict[tuple, float] = {}  # render time per pixel by _cost_key
        self._notice: tuple[str, float] | None = None
        self._pending: tuple[FrameJob, RenderKey] | None = None
        self._submitted_at = 0.0
        self._next_job = 0
        self._dirty = True
        self._last_draw = 0.0
        self._grabs: list[Path] = []
        self._script = ScriptRunner(o.script) if o.script else None
        self.window: Window | None = None
        self.backend: InlineBackend | ProcessBackend | None = None

    # -- properties the script and tests read --------------------------------------------
    @property
    def frames(self) -> int:
        return self.accumulation.frames if self.accumulation.key == self._key() else 0

    @property
    def error(self) -> str | None:
        """The render error of the current settings (None when they render)."""
        if self._error is not None and self._error[0] == self._key():
            return self._error[1]
        return None

    @property
    def render_scale(self) -> float:
        """Render size / framebuffer size now: scale, times drag_scale during a camera drag."""
        return (self.scale or 1.0) * (self.options.drag_scale if self._camera_dragged else 1.0)

    @property
    def render_size(self) -> tuple[int, int]:
        scale = self.render_scale
        return (max(1, round(self.framebuffer[0] * scale)), max(1, round(self.framebuffer[1] * scale)))

    def image(self, sampler: str) -> np.ndarray:
        """The accumulated image of ``sampler`` (one of the samplers shown)."""
        return self.accumulation.mean(sampler)

    # -- the loop ------------------------------------------------------------------------
    def run(self) -> int:
        o = self.options
        try:
            if not o.inline:  # the worker builds its Renderer while the window opens
                self.backend = ProcessBackend(o.scene, o.gl, o.device)
            self.window = Window.open(*self.window_size, o.title, visible=o.visible)
            ctx = self.window.ctx
            if o.inline:
                self.backend = InlineBackend(o.scene, ctx, self._between_inline_draws)
            from fsgl.renderer import is_software

            self.software = is_software(ctx)
            if self.scale is None:
                self.scale = SOFTWARE_SCALE if self.software else 1.0
            loader = ShaderLoader(ctx)
            self.display = ImageDisplay(ctx, loader)
            self.overlay = TextOverlay(ctx, loader)
            self._install_callbacks()
            self.window_size, self.framebuffer = self.window.size, self.window.framebuffer_size
            while not self.quitting:
                self._iterate()
        finally:
            self._close()
        if self.gl_errors:
            raise FsglError(f"OpenGL reported {', '.join(sorted(set(self.gl_errors)))} while drawing the window")
        return 0

    def _iterate(self) -> None:
        handle = self.window.handle
        if glfw.window_should_close(handle):
            self.quit()
            return
        if self._script is not None:
            self._script.step(self)
            if self.quitting:
                return
        self._maybe_submit()  # now: a frame that the script or the events made stale is cancelled
        result = self.backend.poll(0.0)
        if result is not None:
            self._take(result)
            self._maybe_submit()
        if self._dirty or (self.backend.busy and time.monotonic() - self._last_draw > IDLE_WAIT_S):
            self._draw()  # while a frame renders, its elapsed time a few times a second
        scripting = self._script is not None and not self._script.done
        glfw.wait_events_timeout(BUSY_WAIT_S if self.backend.busy or scripting else IDLE_WAIT_S)

    def _key(self) -> RenderKey:
        return self.state.render_key(*self.render_size)

    def _maybe_submit(self) -> None:
        if min(self.framebuffer) < 1:  # minimised: keep what was accumulated
            return
        key = self._key()
        if key != self.accumulation.key:  # any change of what is rendered: start again
            self.accumulation.restart(key)
            self._dirty = True
        if self.backend.busy:
            if self._pending is not None and self._pending[1] != key:
                self.backend.cancel()  # its settings are gone: the next band is its last
            return
        if self.error is not None or self.accumulation.frames >= self.options.max_frames:
            return
        job = FrameJob(self._next_job, key.samplers, key.spp, key.grid, key.seed, key.visibility, key.camera,
                       frame=self.accumulation.frames, rows_per_draw=self._rows_per_draw(key), aa=self.options.aa)
        self._next_job += 1
        self._pending = (job, key)
        self._submitted_at = time.perf_counter()
        self.backend.submit(job)

    def _rows_per_draw(self, key: RenderKey) -> int | None:
        """Rows per band of a frame at ``key``: about BAND_S of rendering each on a software
        renderer, from the last frame's time per pixel at the same settings; one draw on a
        GPU, where a frame takes milliseconds."""
        if not self.software:
            return None
        known = [self._pixel_seconds.get(_cost_key(key, sampler)) for sampler in key.samplers]
        pixels = MIN_BAND_PIXELS if None in known else max(MIN_BAND_PIXELS, BAND_S / max(known))
        return max(1, min(key.camera.height, round(pixels / key.camera.width)))

    def _between_inline_draws(self) -> None:
        """Between two bands of an inline frame: events and script commands, as between
        frames; a frame whose settings changed meanwhile is abandoned."""
        glfw.poll_events()
        if self._script is not None:
            self._script.step(self)
        if self.quitting or glfw.window_should_close(self.window.handle):
            raise FrameCancelled
        if self._pending is not None and self._pending[1] != self._key():
            raise FrameCancelled

    def _take(self, result: FrameResult) -> None:
        pending, self._pending = self._pending, None
        if pending is None or pending[0].job_id != result.job_id or result.cancelled:
            return  # a cancelled frame is never accumulated
        job, key = pending
        pixels = key.camera.width * key.camera.height
        for sampler, seconds in result.seconds.items():
            self._pixel_seconds[_cost_key(key, sampler)] = seconds / pixels
        if key != self.accumulation.key or job.frame != self.accumulation.frames:
            return  # settings changed while it rendered
        if result.error is not None:
            self._error = (key, result.error)
            print(f"fsgl: {result.error}", file=sys.stderr, flush=True)
        else:
            self.accumulation.add(result.images, result.seconds)
            for slot, sampler in enumerate(key.samplers):
                self.display.upload(slot, self.accumulation.mean(sampler))
        self._dirty = True

    # -- drawing -------------------------------------------------------------------------
    def _divider_px(self) -> float:
        return self.state.divider * self.framebuffer[0]

    def _draw(self) -> None:
        ctx, viewport = self.window.ctx, self.framebuffer
        if min(viewport) < 1:
            return
        while self._grabs:
            self._write_grab(self._grabs.pop(0))
        self._compose(ctx.screen)
        glfw.swap_buffers(self.window.handle)
        error = ctx.error
        if error != "GL_NO_ERROR":
            self.gl_errors.append(error)
        self._dirty = False
        self._last_draw = time.monotonic()

    def _compose(self, target: moderngl.Framebuffer) -> None:
        """Draw the picture (image, divider, overlays) into ``target``."""
        ctx, viewport = self.window.ctx, self.framebuffer
        target.use()
        ctx.viewport = (0, 0, *viewport)
        ctx.enable_only(moderngl.NOTHING)  # every pass sets its own state (the overlay: blending)
        ctx.clear(0.08, 0.08, 0.08)
        key = self.accumulation.key
        split = self.state.split and key is not None and len(key.samplers) == 2
        self.display.draw(viewport, self.state.exposure, split, self._divider_px())
        if self.state.show_overlay:
            self._draw_overlay(viewport, split)

    def _status_rows(self) -> tuple[tuple[str, ...], ...]:
        s, acc = self.state, self.accumulation
        samplers = s.samplers()
        frames = f"frames {acc.frames} / {self.options.max_frames}"
        if self.backend is not None and self.backend.busy and self.error is None:
            frames += f", rendering frame {acc.frames + 1}: {time.perf_counter() - self._submitted_at:.1f} s"
        times = ", ".join(f"{name} {acc.seconds[name] * 1000:.0f} ms" for name in samplers if name in acc.seconds)
        w, h = self.render_size
        scale = f"scale {self.scale:g}" + (f" x drag {self.options.drag_scale:g}" if self._camera_dragged else "")
        return ((f"{' | '.join(samplers)}   {s.visibility} visibility   M {s.spp}   grid {s.grid[0]}x{s.grid[1]}",),
                (frames,),
                (f"frame time {times or '-'}",),
                (f"render {w}x{h} ({scale})   exposure {s.exposure:+g}   H: help",))

    def _draw_overlay(self, viewport: tuple[int, int], split: bool) -> None:
        margin = 6
        if self.state.show_help:  # alone: it covers most of a small window
            rows = tuple(help_rows())
            w, h = self.overlay.block_size("help", rows, size=12, box=OPAQUE_BOX)
            self.overlay.draw("help", rows, max(0, (viewport[0] - w) / 2), max(0, (viewport[1] - h) / 2),
                              viewport, size=12, box=OPAQUE_BOX)
            return
        status = self._status_rows()
        self.overlay.draw("status", status, margin, margin, viewport, size=12)
        y = margin + self.overlay.block_size("status", status, size=12)[1] + margin
        message, colour = None, WHITE
        if self.error is not None:
            message, colour = f"error: {self.error}", RED
        elif self._notice is not None and time.monotonic() < self._notice[1]:
            message = self._notice[0]
        if message:
            width = max(20, (viewport[0] - 2 * margin - 10) // 7)
            rows = tuple((line,) for line in textwrap.wrap(message, width))
            self.overlay.draw("message", rows, margin, y, viewport, colour)
        if split:
            left, right = (((name,),) for name in self.accumulation.key.samplers)
            lw, lh = self.overlay.block_size("left", left)
            x = self._divider_px()
            self.overlay.draw("left", left, x - lw - margin, viewport[1] - lh - margin, viewport)
            self.overlay.draw("right", right, x + margin, viewport[1] - lh - margin, viewport)

    # -- glfw callbacks (the --script runner calls the same ones) -------------------------
    def _install_callbacks(self) -> None:
        handle = self.window.handle
        glfw.set_key_callback(handle, self.on_key)
        glfw.set_mouse_button_callback(handle, self.on_mouse_button)
        glfw.set_cursor_pos_callback(handle, self.on_cursor_pos)
        glfw.set_scroll_callback(handle, self.on_scroll)
        glfw.set_framebuffer_size_callback(handle, self.on_framebuffer_size)
        glfw.set_window_size_callback(handle, self.on_window_size)
        glfw.set_window_close_callback(handle, self.on_close)
        glfw.set_window_refresh_callback(handle, self.on_refresh)

    def on_key(self, window, key: int, scancode: int, action: int, mods: int) -> None:
        binding = binding_for(key, mods)
        if binding is None or action == glfw.RELEASE:
            return
        if action == glfw.REPEAT and binding.action not in REPEATABLE:
            return
        self._dirty = True
        if binding.action == "screenshot":
            try:
                self.screenshot()
            except FsglError as exc:  # e.g. the folder became unwritable: say so, go on
                self._notify(str(exc))
        elif binding.action == "quit":
            self.quit()
        else:
            notice = self.state.apply(binding.action, binding.argument)
            if notice:
                self._notify(notice)

    def on_mouse_button(self, window, button: int, action: int, mods: int) -> None:
        if action == glfw.RELEASE:
            if self._drag is not None and self._drag.button == button:
                self._drag = None
                if self._camera_dragged:  # the drag stops: full scale again
                    self._camera_dragged = False
                    self._dirty = True
            return
        if action != glfw.PRESS or self._drag is not None:
            return
        x_px = self.cursor[0] * self.framebuffer[0] / max(1, self.window_size[0])
        if button == glfw.MOUSE_BUTTON_LEFT and self.state.split and abs(x_px - self._divider_px()) <= DIVIDER_GRAB_PX:
            mode = "divider"
        elif button == glfw.MOUSE_BUTTON_LEFT and not mods & glfw.MOD_SHIFT:
            mode = "orbit"
        else:
            mode = "pan"
        self._drag = _Drag(mode, button)

    def on_cursor_pos(self, window, x: float, y: float) -> None:
        dx, dy = x - self.cursor[0], y - self.cursor[1]
        self.cursor = (float(x), float(y))
        drag = self._drag
        if drag is None:
            return
        height = self.window_size[1]
        if drag.mode in ("orbit", "pan") and (dx or dy):
            self._camera_dragged = True
        if drag.mode == "orbit":
            self.state.camera.orbit(dx, dy, height)
        elif drag.mode == "pan":
            self.state.camera.pan(dx, dy, height)
        else:
            self.state.set_divider(x / max(1, self.window_size[0]))
        self._dirty = True

    def on_scroll(self, window, dx: float, dy: float) -> None:
        self.state.camera.zoom(dy)
        self._dirty = True

    def on_framebuffer_size(self, window, width: int, height: int) -> None:
        self.framebuffer = (int(width), int(height))
        self._dirty = True

    def on_window_size(self, window, width: int, height: int) -> None:
        self.window_size = (int(width), int(height))
        self._dirty = True

    def on_close(self, window) -> None:
        self.quit()

    def on_refresh(self, window) -> None:
        self._dirty = True

    # -- actions -------------------------------------------------------------------------
    def quit(self) -> None:
        self.quitting = True

    def _notify(self, message: str) -> None:
        self._notice = (message, time.monotonic() + NOTICE_S)
        print(f"fsgl: {message}", file=sys.stderr, flush=True)

    def screenshot(self) -> list[Screenshot]:
        """EXR (linear) and PNG (exposure, sRGB: as ``fsgl render --out x.png``) of each
        shown sampler's accumulated image, at the render size, and a JSON file of the
        settings and camera (Screenshot.settings), named ``fsgl-<YYYYmmdd-HHMMSS>-<sampler>``
        (``-2``, ``-3``, ... if taken)."""
        from fsgl.image_io import write_image

        acc = self.accumulation
        if acc.key is None or acc.frames == 0 or acc.key != self._key():
            self._notify("no frame accumulated yet: nothing to save")
            return []
        stamp = time.strftime("%Y%m%d-%H%M%S")
        folder = Path(self.options.screenshot_dir)
        taken = []
        key = acc.key
        for sampler in key.samplers:
            stem, n = f"fsgl-{stamp}-{sampler}", 1
            while any((folder / f"{stem}{suffix}").exists() for suffix in (".exr", ".png", ".json")):
                n += 1
                stem = f"fsgl-{stamp}-{sampler}-{n}"
            exr, png, settings = (folder / f"{stem}{suffix}" for suffix in (".exr", ".png", ".json"))
            image = acc.mean(sampler)
            write_image(exr, image)
            write_image(png, image, self.state.exposure)
            shot = Screenshot(exr, png, sampler, key, acc.frames, self.state.exposure, self.options.aa)
            text = json.dumps(shot.settings(), indent=2) + "\n"
            write_atomically(settings, lambda tmp: tmp.write_text(text, encoding="utf-8"))
            w, h = key.camera.width, key.camera.height
            print(f"wrote {exr}, {png} and {settings.name} ({sampler}, {key.visibility} visibility, M={key.spp}, "
                  f"grid {key.grid[0]}x{key.grid[1]}, {acc.frames} frame{'s' * (acc.frames != 1)}, {w}x{h}, "
                  f"exposure {self.state.exposure:+g})", flush=True)
            taken.append(shot)
        self.screenshots.extend(taken)
        return taken

    def grab(self, path: Path) -> None:
        """Write the window's next drawn picture (overlays included) to PNG ``path``."""
        if Path(path).suffix.lower() != ".png":
            raise FsglError(f"{path}: a window grab is written as .png")
        check_writable_folder(Path(path))
        self._grabs.append(Path(path))
        self._dirty = True

    @property
    def grab_pending(self) -> bool:
        return bool(self._grabs)

    def read_window(self) -> np.ndarray:
        """(H, W, 3) uint8: the picture the window shows now, row 0 = top. Drawn again into
        an RGBA8 framebuffer with the same calls (moderngl cannot read the default
        framebuffer of a core context: GL_INVALID_OPERATION)."""
        ctx = self.window.ctx
        w, h = self.framebuffer
        texture = ctx.texture((w, h), 4, dtype="f1")
        fbo = ctx.framebuffer([texture])
        try:
            self._compose(fbo)
            pixels = np.frombuffer(fbo.read(components=3), np.uint8).reshape(h, w, 3)[::-1]
        finally:
            fbo.release()
            texture.release()
        ctx.screen.use()
        return np.ascontiguousarray(pixels)

    def _write_grab(self, path: Path) -> None:
        from PIL import Image

        pixels = self.read_window()
        write_atomically(path, lambda tmp: Image.fromarray(pixels, "RGB").save(tmp, format="PNG"))
        print(f"wrote {path} (the window, {pixels.shape[1]}x{pixels.shape[0]})", flush=True)

    def _close(self) -> None:
        if self.backend is not None:
            self.backend.close()
            self.backend = None
        if self.window is not None and self.window.handle is not None:
            ctx = self.window.ctx
            glfw.hide_window(self.window.handle)
            for part in ("display", "overlay"):
                if hasattr(self, part):
                    getattr(self, part).release()
            error = ctx.error
            if error != "GL_NO_ERROR":
                self.gl_errors.append(error)
            self.window.close()
