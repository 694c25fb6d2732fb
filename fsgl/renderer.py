"""Renderer: runs the passes for a Scene and returns a linear HDR image.

    renderer = Renderer(scene)               # uploads geometry, BVH and environment once
    image = renderer.render("fs", spp=32)    # (H, W, 3) float32, row 0 = top
    image = renderer.render(RenderSettings("mis", 32, aa=1))  # the same, as data
    image, aovs = renderer.render_with_aovs(["depth", "object"], "fs", spp=32)  # + G-buffer AOVs

``fsgl.render(scene, ...)`` is the one-call form. What a render runs is planned once
(fsgl.pass_plan.PassPlan); the settings that decide the image are fsgl.settings.RenderSettings,
what a caller hears of it fsgl.render_hooks.RenderHooks.
"""

from __future__ import annotations

import functools
import warnings
from contextlib import ExitStack, contextmanager
from dataclasses import replace
from typing import Any, Callable, Collection, Iterator, Sequence, TypeVar, cast

import moderngl
import numpy as np

from fsgl.aovs import CENTRE, AovSum, check_aovs, render_aovs
from fsgl.defaults import DEFAULT_SAMPLER
from fsgl.emitters import EmitterTables
from fsgl.envmap import EnvironmentMap, MapLimits
from fsgl.errors import FsglError
from fsgl.gbuffer_cache import GBufferCache
from fsgl.geometry import SceneGeometry
from fsgl.materials.textures import MAX_TEXTURE_BYTES, check_texture_memory
from fsgl.gl import ShaderLoader, create_headless_context, make_current
from fsgl.passes import gbuffer_layout
from fsgl.passes.edge_pass import EdgePass
from fsgl.passes.gbuffer import GBuffer, GBufferPass, check_face_count
from fsgl.passes.pixel_mask import PixelMask
from fsgl.pass_plan import LightingPassPlan, PassPlan
from fsgl.pass_timer import PassTimer, Untimed
from fsgl.passes.lighting import EnvironmentTextures, LightingPass
from fsgl.render_hooks import RenderHooks
from fsgl.scene import Camera, Environment, Scene
from fsgl.settings import BACKGROUNDS, RenderSettings
from fsgl.visibility import (DEFAULT_CUBE_FACE_SIZE, DEFAULT_VOXEL_RESOLUTION, MODES, NO_VISIBILITY,
                             VisibilityOptions, VisibilityStructure, check_visibility)

_UNTIMED = Untimed()
_NO_HOOKS = RenderHooks()

# Size checks before allocating (see Renderer._check_image_size). Estimates per pixel:
# the host holds the float64 accumulator, a float32 RGBA read-back and the float32 image
# (plus a float64 temporary); the passes hold the G-buffer's RGBA32F targets and depth
# buffer (fsgl/passes/gbuffer_layout.py) and the RGBA32F lighting target, in system
# memory on a software renderer;
# anti-aliasing keeps aa - 1 more G-buffers and reads back a byte of edge mask.
HOST_BYTES_PER_PIXEL = 24 + 16 + 12 + 24
GBUFFER_BYTES_PER_PIXEL = gbuffer_layout.BYTES_PER_PIXEL
DEVICE_BYTES_PER_PIXEL = GBUFFER_BYTES_PER_PIXEL + 16
EDGE_MASK_BYTES_PER_PIXEL = 1
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swiftshader")


def is_software(ctx: moderngl.Context) -> bool:
    """Whether ``ctx`` renders on the CPU (its textures and targets live in host memory)."""
    return any(name in str(ctx.info.get("GL_RENDERER", "")).lower() for name in SOFTWARE_RENDERERS)


Method = TypeVar("Method", bound=Callable[..., Any])


def on_its_context(method: Method) -> Method:
    """A Renderer method run with the Renderer's GL context made current first: a GL
    object's name means something only on the context that made it, and a process may
    make other contexts current between two calls (another Renderer's, pyrender's)."""
    @functools.wraps(method)
    def on_context(self: "Renderer", *args: Any, **kwargs: Any) -> Any:
        make_current(self.ctx)
        return method(self, *args, **kwargs)
    return cast(Method, on_context)


def settings_of(settings: RenderSettings | str, spp: int | None, options: dict[str, Any]) -> RenderSettings:
    """``settings`` as given, or a sampler's name with ``spp`` and the other RenderSettings
    fields by keyword (``render("mis", 32, seed=3, aa=1)``), checked."""
    if isinstance(settings, RenderSettings):
        if spp is not None or options:
            raise TypeError("give a RenderSettings or a sampler's name with options, not both")
        return settings.checked()
    fields: dict[str, Any] = {"sampler": settings, "spp": spp, **options}  # sampler= by keyword too
    return RenderSettings(**fields).checked()


class Renderer:
    """A scene uploaded to the GPU once and rendered many times (samplers, cameras, frames).

    Building one loads the meshes and the environment map, builds the BVH (`exact`
    visibility; the other modes on first use), uploads the map's sampling tables and
    compiles the passes: seconds for a large scene, so keep the Renderer and call
    ``render`` again rather than ``fsgl.render`` in a loop. Call ``release`` when done
    (or let the GL context go).

        renderer = Renderer(fsgl.load_scene("assets/scenes/default.toml"))
        image = renderer.render("fs-product", spp=32)
        reference = renderer.render("reference", spp=4096, pixel_filter="box")
        renderer.release()

    Args:
        scene: what to render: camera, environment, objects (fsgl.Scene).
        ctx: a moderngl context to render on; default: a new headless one
            (fsgl.gl.create_headless_context: EGL, else OSMesa).
        voxel_resolution: voxels along the scene's longest side for `voxel` visibility.
        cube_face_size: texels of a face of the `cube` visibility's distance maps.
    """

    def __init__(self, scene: Scene, ctx: moderngl.Context | None = None,
                 voxel_resolution: int = DEFAULT_VOXEL_RESOLUTION,
                 cube_face_size: int = DEFAULT_CUBE_FACE_SIZE) -> None:
        self.scene = scene
        self.visibility_options = VisibilityOptions(voxel_resolution, cube_face_size)
        self.ctx = ctx or create_headless_context()
        self.loader = ShaderLoader(self.ctx)
        make_current(self.ctx)
        self._upload(scene)

    def _upload(self, scene: Scene) -> None:
        self.geometry = SceneGeometry.from_scene(scene)
        with warnings.catch_warnings():
            if scene.lights or self.geometry.emissive:  # a night scene lit by its lamps: a black sky is meant
                warnings.filterwarnings("ignore", message=".*the environment is black")
            self.envmap = EnvironmentMap.load(scene.environment, MapLimits.of(self.ctx))
        # Visibility structures by mode: the BVH (`exact`) now, so that a scene too large
        # for it is refused before the passes are built; the others on first use.
        self._visibility: dict[str, VisibilityStructure] = {}
        check_face_count(self.ctx, len(self.geometry.mesh.faces))  # the G-buffer's limit, before the BVH's
        limits = texture_limits(self.ctx)
        check_texture_memory(scene.objects, *limits)
        self.visibility_structure("exact")
        self.environment = EnvironmentTextures(self.ctx, self.envmap)
        self.gbuffer_pass = GBufferPass(self.ctx, self.loader, self.geometry)
        # Renders of one view shade the same G-buffers; max_bytes = 0 draws them every time.
        self.gbuffer_cache = GBufferCache(self.gbuffer_pass.render)
        self.edge_pass = EdgePass(self.ctx, self.loader)
        emitters = EmitterTables.of(self.geometry, limits[1])  # the atlas's side: the device's
        self.lighting = LightingPass(self.ctx, self.loader, self.environment, self.geometry.cube_shadow_offset(),
                                     glossy=self.geometry.glossy, lights=scene.lights,
                                     emitters=emitters.upload(self.ctx) if emitters is not None else None)
        # False: no shadow test at all (fsgl.visibility.none), for the tools that time the
        # visibility work as the difference.
        self.shadow_test = True

    @on_its_context
    def set_environment(self, environment: Environment) -> None:
        """Light the scene by ``environment`` from now on, keeping the geometry, the visibility
        structures and the compiled programs (`fsgl batch`: one Renderer, many maps). The same
        map at another rotation is only turned; another map or scale is loaded and uploaded."""
        if replace(environment, rotation_deg=0.0) == replace(self.scene.environment, rotation_deg=0.0):
            self.envmap = replace(self.envmap, rotation_deg=environment.rotation_deg)
            self.environment.turn(self.envmap)
        else:
            envmap = EnvironmentMap.load(environment, MapLimits.of(self.ctx))
            textures = EnvironmentTextures(self.ctx, envmap)
            self.environment.release()
            self.envmap, self.environment = envmap, textures
            self.lighting.environment = textures
        self.scene = replace(self.scene, environment=environment)

    @on_its_context
    def gbuffer(self, camera: Camera | None = None) -> GBuffer:
        """The G-buffer pass's textures for ``camera`` (default: the scene's)."""
        return self.gbuffer_pass.render(camera or self.scene.camera)

    @on_its_context
    def aovs(self, names: str | Sequence[str], camera: Camera | None = None,
             jitters: Sequence[tuple[float, float]] = (CENTRE,),
             point: tuple[float, float] = CENTRE, objects: Collection[int] | None = None) -> dict[str, np.ndarray]:
        """The AOVs ``names`` (fsgl.aovs.AOVS: depth, normal, albedo, position, object,
        coverage) as arrays, row 0 = top. One G-buffer pass per sub-pixel jitter, so that a
        caller that jitters its colour passes can pass the same offsets: the box AOVs
        (albedo, coverage) are averaged over them; the point AOVs are sampled at ``point``
        (default the pixel centre), with one more pass if the jitters leave it out. The
        default: pixel centres, as render's. ``objects``: the indices of the scene objects
        drawn (default: all; a data set's masks of one object alone)."""
        camera = camera or self.scene.camera
        self._check_image_size(camera)
        with _out_of_memory_as_error(self.ctx, camera):
            return render_aovs(functools.partial(self.gbuffer_pass.render, objects=objects), camera, names,
                               jitters, point)

    @on_its_context
    def visibility_structure(self, mode: str) -> VisibilityStructure:
        """The structure that answers mode ``mode``'s shadow queries, built on first use."""
        if mode not in self._visibility:
            self._visibility[mode] = MODES[check_visibility(mode)].build(
                self.ctx, self.loader, self.geometry, self.visibility_options)
        return self._visibility[mode]

    def render(self, settings: RenderSettings | str = DEFAULT_SAMPLER, spp: int | None = None, *,
               camera: Camera | None = None, hooks: RenderHooks | None = None, **options: Any) -> np.ndarray:
        """The image as (H, W, 3) float32 linear radiance, row 0 = top.

        ``settings``: a RenderSettings (fsgl.settings, which says what each field does), or
        a sampler's name with ``spp`` and any other RenderSettings field by keyword:
        ``render("fs-product", 32, seed=3, aa=1, visibility="voxel")``. ``camera``: the
        view (default the scene's). ``hooks`` (fsgl.render_hooks): progress, draws cut
        into bands with a callback between them, pass timings; none changes the image.

        With aa = N > 1 (docs/conventions.md 4) pixels whose N G-buffer samples disagree
        (fsgl.edges) are shaded at each position with ceil(M/N) samples and averaged, a
        box-filtered pixel; the other pixels keep the centre render. ``pixel_filter="box"``
        instead jitters each pass over the pixel (fsgl.pass_plan). ``frame`` k continues
        the random streams and the reference's sequence after the passes of frames
        0..k-1, and moves the grid points by ``grid_shift(k)`` and the sub-pixel positions
        along the R2 sequence: frames to be averaged (``fsgl view``).

        Raises:
            FsglError: a bad setting (unknown sampler or mode, M too large for the grid,
                an image too large for the driver), in one line that says what to change.
        """
        return self._render(settings_of(settings, spp, options), camera or self.scene.camera, hooks, ())[0]

    def render_with_aovs(self, aovs: str | Sequence[str], settings: RenderSettings | str = DEFAULT_SAMPLER,
                         spp: int | None = None, *, camera: Camera | None = None,
                         hooks: RenderHooks | None = None,
                         **options: Any) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``render``'s image and the AOVs ``aovs`` (fsgl.aovs.AOVS) of the G-buffers it
        rendered: the box AOVs the mean over its sub-pixel positions (PassPlan.positions),
        the point AOVs (depth, normal, position, object) the pixel centre's."""
        names = check_aovs(aovs)  # a bad name fails before rendering
        return self._render(settings_of(settings, spp, options), camera or self.scene.camera, hooks, names)

    @on_its_context
    def _render(self, settings: RenderSettings, camera: Camera, hooks: RenderHooks | None,
                aov_names: tuple[str, ...]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        plan = PassPlan.of(settings)
        hooks = hooks or _NO_HOOKS
        self._check_image_size(camera, settings.aa)
        structure = self.visibility_structure(settings.visibility) if self.shadow_test else NO_VISIBILITY
        aovs = AovSum(aov_names)
        with _out_of_memory_as_error(self.ctx, camera), _LightingRun(self, camera, plan, structure, hooks) as run:
            # RGBA: alpha is 1 where a position sees an object, 0 where it sees the background.
            accumulated = np.zeros((camera.height, camera.width, 4), np.float64)
            gbuffer: GBuffer | None = None
            used = plan.centre[0].jitter
            for done, lighting in enumerate(plan.centre, 1):
                if gbuffer is None or lighting.jitter != used:
                    if gbuffer is not None:  # the box filter's passes: one G-buffer at a time
                        run.drop(gbuffer)
                    gbuffer, used = run.gbuffer(lighting.jitter, aovs), lighting.jitter
                accumulated += run.shade(gbuffer, plan.settings, lighting)
                run.advanced(done)
            image = accumulated / len(plan.centre)
            if plan.anti_aliased:
                # Position 0 is the centre passes' (M samples); positions 1..N-1 add their edge
                # passes (ceil(M/N) samples), and each position weighs 1/N: the box filter.
                # Their G-buffers are kept from the edge mask to the edge passes: rendering
                # one is mostly vertex work, as dear at 256x192 as the edge passes themselves.
                assert gbuffer is not None
                jitters = (used, *(passes[0].jitter for passes in plan.edges))
                gbuffers = [gbuffer] + [run.gbuffer(jitter, aovs) for jitter in jitters[1:]]
                edges = self.gbuffer_cache.edges(camera, jitters, lambda: self.edge_pass.mask(gbuffers), run.drawn)
                mask = run.mask(edges)
                edge_sum = np.zeros((int(edges.sum()), 4), np.float64)
                done = len(plan.centre)
                for g, passes in zip(gbuffers[1:], plan.edges):
                    for lighting in passes:
                        if edges.any():
                            edge_sum += run.shade(g, plan.edge_settings, lighting, mask)[edges]
                        done += 1
                        run.advanced(done)
                image[edges] = (image[edges] + edge_sum / len(plan.edges[0])) / settings.aa
            run.point_for(aovs)
        # RGB on the environment (its alpha is 1 throughout); RGBA, premultiplied, on a transparent background.
        image = image[..., :3 if settings.background == BACKGROUNDS[0] else 4].astype(np.float32)
        bad = ~np.isfinite(image)
        if bad.any():  # a renderer bug, never a silent NaN image
            raise FsglError(f"internal error: {int(bad.any(axis=2).sum())} pixels are not finite "
                            f"with sampler {settings.sampler}")
        return image, aovs.result()

    def _check_image_size(self, camera: Camera, aa: int = 1) -> None:
        """Refuse an image the driver cannot render, or that would not fit in memory."""
        w, h = camera.width, camera.height
        info = self.ctx.info
        side = min(int(info["GL_MAX_TEXTURE_SIZE"]), *(int(d) for d in info["GL_MAX_VIEWPORT_DIMS"]))
        if max(w, h) > side:
            raise FsglError(f"a {w}x{h} image is larger than this OpenGL driver renders "
                            f"({side} pixels a side); use a smaller --width/--height")
        software = is_software(self.ctx)
        kept = (aa - 1) * GBUFFER_BYTES_PER_PIXEL if software else 0
        need = w * h * (HOST_BYTES_PER_PIXEL + (DEVICE_BYTES_PER_PIXEL if software else 0) + kept
                        + (EDGE_MASK_BYTES_PER_PIXEL if aa > 1 else 0))
        available = available_memory()
        if available is not None and need > available:
            raise FsglError(f"a {w}x{h} image needs about {need / 2**30:.1f} GiB of memory and "
                            f"{available / 2**30:.1f} GiB are available; use a smaller --width/--height")

    @on_its_context
    def release(self) -> None:
        """Free the GL objects: passes, environment textures, visibility structures."""
        self.lighting.release()
        self.gbuffer_cache.clear()
        self.gbuffer_pass.release()
        self.edge_pass.release()
        self.environment.release()
        for structure in self._visibility.values():
            structure.release()
        self._visibility.clear()


class _LightingRun:
    """The GL objects of one render -- its lighting target, the G-buffers it keeps, the edge
    mask -- released when it ends, however it ends; and its passes, shaded and read back."""

    def __init__(self, renderer: Renderer, camera: Camera, plan: PassPlan, structure: VisibilityStructure,
                 hooks: RenderHooks) -> None:
        self.renderer, self.camera, self.plan, self.structure, self.hooks = renderer, camera, plan, structure, hooks
        self.timer: PassTimer = hooks.pass_timer or _UNTIMED
        # The objects the camera sees: a transparent background leaves out the backdrops.
        objects = renderer.scene.objects
        self.drawn = None if plan.settings.background == BACKGROUNDS[0] or not any(o.backdrop for o in objects) \
            else tuple(k for k, obj in enumerate(objects) if not obj.backdrop)
        self.owned = ExitStack()

    def __enter__(self) -> "_LightingRun":
        ctx, camera = self.renderer.ctx, self.camera
        with ExitStack() as setup:
            self.target_texture = ctx.texture((camera.width, camera.height), 4, dtype="f4")
            setup.callback(self.target_texture.release)
            self.target = ctx.framebuffer([self.target_texture])
            setup.callback(self.target.release)
            self.owned = setup.pop_all()
        self.kept: list[GBuffer] = []  # acquired from the renderer's G-buffer cache
        self.owned.callback(lambda: [self.renderer.gbuffer_cache.release(g) for g in self.kept])
        return self

    def __exit__(self, *exc: object) -> None:
        self.owned.close()

    def gbuffer(self, jitter: tuple[float, float], aovs: AovSum) -> GBuffer:
        """A G-buffer at ``jitter`` (drawn, or kept from an earlier render of the view),
        held until ``drop`` or the end; its AOVs go into ``aovs``."""
        gbuffer = self._acquire(jitter)
        aovs.add(gbuffer, jitter)
        return gbuffer

    def point_for(self, aovs: AovSum) -> None:
        """The point AOVs' G-buffer at the pixel centres, where the colour's positions left
        it out (the box filter, a later frame): theirs alone, not the box AOVs'."""
        if aovs.needs_point:
            aovs.add_point(self._acquire(aovs.point))

    def _acquire(self, jitter: tuple[float, float]) -> GBuffer:
        with self.timer.gpu("gbuffer"):
            gbuffer = self.renderer.gbuffer_cache.acquire(self.camera, jitter, self.drawn, self.plan.footprint_scale)
        self.kept.append(gbuffer)
        return gbuffer

    def drop(self, gbuffer: GBuffer) -> None:
        self.kept.remove(gbuffer)
        self.renderer.gbuffer_cache.release(gbuffer)

    def mask(self, edges: np.ndarray) -> PixelMask:
        """The edge mask for the edge passes (fsgl/passes/pixel_mask.py), released at the end."""
        mask = PixelMask.of(self.renderer.ctx, edges)
        self.owned.callback(mask.release)
        return mask

    def shade(self, gbuffer: GBuffer, settings: RenderSettings, lighting: LightingPassPlan,
              mask: PixelMask | None = None) -> np.ndarray:
        """One lighting pass, in bands, read back: (H, W, 4) float32 RGBA, row 0 = top."""
        camera, hooks = self.camera, self.hooks
        for rows in _bands(camera.height, hooks.rows_per_draw):
            with self.timer.gpu("lighting"):
                self.renderer.lighting.render(gbuffer, camera, settings, lighting, self.structure, self.target,
                                              rows, mask)
            if hooks.between_draws is not None:
                self.renderer.ctx.finish()
                hooks.between_draws()
        with self.timer.wall("readback"):
            pixels = np.frombuffer(self.target_texture.read(), np.float32)
            return pixels.reshape(camera.height, camera.width, 4)[::-1]

    def advanced(self, done: int) -> None:
        if self.hooks.progress is not None:
            self.hooks.progress(done, self.plan.total)


def _bands(height: int, rows_per_draw: int | None) -> Iterator[tuple[int, int] | None]:
    """GL window rows (first, count) of each band from the image top; None: all in one."""
    if rows_per_draw is None or rows_per_draw >= height:
        yield None
        return
    for top in range(0, height, rows_per_draw):  # image rows top..top+n-1; GL y counts up
        count = min(rows_per_draw, height - top)
        yield height - top - count, count


def texture_limits(ctx: moderngl.Context) -> tuple[int, int, str]:
    """(bytes, side, whose) that a scene's textures may take on ``ctx``'s device: its
    GL_MAX_TEXTURE_SIZE, and MAX_TEXTURE_BYTES, or on a software driver (textures in host
    memory) at most half the memory available."""
    side = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
    budget = MAX_TEXTURE_BYTES
    available = available_memory()
    if available is not None and is_software(ctx):
        budget = min(budget, available // 2)
    return budget, side, f" on {ctx.info.get('GL_RENDERER', 'this OpenGL driver')}"


def available_memory() -> int | None:
    """Bytes of memory available to new allocations (Linux: MemAvailable), or None."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


@contextmanager
def _out_of_memory_as_error(ctx: moderngl.Context, camera: Camera) -> Iterator[None]:
    """The driver running out of memory for the image's buffers as a one-line FsglError.

    Drivers report it only in the GL error flag (llvmpipe refuses textures of 2 GiB and
    more), and moderngl then fails later, e.g. on an incomplete framebuffer.
    """
    _ = ctx.error  # reading clears a stale flag, so only this render's errors count
    message = (f"out of graphics memory for a {camera.width}x{camera.height} image; "
               f"use a smaller --width/--height")
    try:
        yield
    except moderngl.Error:
        if ctx.error != "GL_OUT_OF_MEMORY":
            raise
        raise FsglError(message) from None
    if ctx.error == "GL_OUT_OF_MEMORY":
        raise FsglError(message)


def render(scene: Scene, settings: RenderSettings | str = DEFAULT_SAMPLER, spp: int | None = None, *,
           ctx: moderngl.Context | None = None, hooks: RenderHooks | None = None,
           aovs: str | Sequence[str] | None = None,
           **options: Any) -> np.ndarray | tuple[np.ndarray, dict[str, np.ndarray]]:
    """Render ``scene`` once: (H, W, 3) float32 linear radiance; with ``aovs`` (names of
    fsgl.aovs.AOVS), ``(image, {name: array})``, the AOVs of the G-buffers the colour passes
    rendered (Renderer.render_with_aovs).

    One Renderer is built, used and released: to render a scene more than once, keep a
    Renderer instead.

        image = fsgl.render(fsgl.load_scene("assets/scenes/default.toml"), spp=32)
        image, aovs = fsgl.render(scene, aovs="depth,object")

    Args:
        scene: what to render (fsgl.load_scene makes one from a file, a dict or a model).
        settings: a RenderSettings, or a sampler's name (default `fs-product`) with ``spp``
            and the other RenderSettings fields by keyword (seed, grid, visibility,
            pixel_filter, aa, frame), as Renderer.render takes them.
        spp: M, the visibility-tested samples per pixel; default the sampler's.
        ctx: a moderngl context to render on; default a new headless one.
        hooks: progress and the other RenderHooks (fsgl.render_hooks).
        aovs: AOV names (a list or ``"depth,object"``): depth, normal, albedo, position, object, coverage.

    Returns:
        The image; with ``aovs``, the pair ``(image, {name: array})``.
    """
    names = check_aovs(aovs) if aovs is not None else None  # a bad name fails before rendering
    checked = settings_of(settings, spp, options)
    renderer = Renderer(scene, ctx)
    try:
        if names is None:
            return renderer.render(checked, hooks=hooks)
        return renderer.render_with_aovs(names, checked, hooks=hooks)
    finally:
        renderer.release()
