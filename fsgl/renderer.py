"""Renderer: runs the passes for a Scene and returns a linear HDR image.

    renderer = Renderer(scene)               # uploads geometry, BVH and environment once
    image = renderer.render(sampler="fs", spp=32)   # (H, W, 3) float32, row 0 = top
    aovs = renderer.aovs(["depth", "object"])       # G-buffer AOVs (fsgl/aovs.py), a dict of arrays

``fsgl.render(scene, ...)`` is the one-call form.
"""

from __future__ import annotations

import math
from contextlib import ExitStack, contextmanager
from dataclasses import replace
from typing import Callable, Iterator, Sequence

import moderngl
import numpy as np

from fsgl.aovs import check_aovs, render_aovs
from fsgl.defaults import DEFAULT_AA, DEFAULT_GRID, DEFAULT_SAMPLER, DEFAULT_SEED, DEFAULT_VISIBILITY, REFERENCE_PASS_SPP
from fsgl.envmap import EnvironmentMap, MapLimits
from fsgl.edges import EDGE_TARGETS, edge_mask
from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.materials.textures import check_texture_memory
from fsgl.gl import ShaderLoader, create_headless_context
from fsgl.passes import gbuffer_layout
from fsgl.passes.gbuffer import GBuffer, GBufferPass, check_face_count
from fsgl.pass_timer import PassTimer, Untimed
from fsgl.passes.lighting import EnvironmentTextures, LightingPass
from fsgl.scene import Camera, Environment, Scene
from fsgl.settings import RenderSettings, check_aa
from fsgl.visibility import (DEFAULT_CUBE_FACE_SIZE, DEFAULT_VOXEL_RESOLUTION, MODES, VisibilityOptions,
                             VisibilityStructure, check_visibility)

ProgressCallback = Callable[[int, int], None]  # (passes done, passes in all)
_UNTIMED = Untimed()
PIXEL_FILTERS = ("center", "box")
_R2 = (0.7548776662466927, 0.5698402909980532)  # Roberts' R2 sequence

# Size checks before allocating (see Renderer._check_image_size). Estimates per pixel:
# the host holds the float64 accumulator, a float32 RGBA read-back and the float32 image
# (plus a float64 temporary); the passes hold the G-buffer's RGBA32F targets and depth
# buffer (fsgl/passes/gbuffer_layout.py) and the RGBA32F lighting target, in system
# memory on a software renderer;
# anti-aliasing keeps aa - 1 more G-buffers and reads back EDGE_TARGETS of each.
HOST_BYTES_PER_PIXEL = 24 + 16 + 12 + 24
GBUFFER_BYTES_PER_PIXEL = gbuffer_layout.BYTES_PER_PIXEL
DEVICE_BYTES_PER_PIXEL = GBUFFER_BYTES_PER_PIXEL + 16
EDGE_READ_BYTES_PER_PIXEL = len(EDGE_TARGETS) * gbuffer_layout.BYTES_PER_TARGET
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swiftshader")
# pass_index of the edge passes (aa > 1) starts here: random streams (and the reference's
# sequence) of their own, apart from the centre passes' of any frame.
EDGE_PASS_BASE = 1 << 24


def r2_offset(k: int) -> tuple[float, float]:
    """Point k of Roberts' R2 sequence, centred: in [-1/2, 1/2)^2, (0, 0) at k = 0."""
    return ((0.5 + k * _R2[0]) % 1.0 - 0.5, (0.5 + k * _R2[1]) % 1.0 - 0.5)


def pass_jitter(pixel_filter: str, pass_index: int) -> tuple[float, float]:
    """Sub-pixel sample offset of a pass: 0 for `center` (docs/conventions.md 4); for `box`, a
    stratified R2 sequence over the pixel, so that the passes together integrate the
    pixel footprint as a box reconstruction filter does (Mitsuba's `box`)."""
    return (0.0, 0.0) if pixel_filter == "center" else r2_offset(pass_index + 1)


def aa_positions(aa: int, frame: int = 0) -> list[tuple[float, float]]:
    """Sub-pixel positions of frame ``frame`` under anti-aliasing (Renderer.render(aa=...)):
    first the centre passes' position, R2 point ``frame`` (the centre in frame 0, so that
    frames move every pixel over its box), then the edge passes', R2 points frame·aa + 1 ..
    frame·aa + aa − 1. Frame 0 takes R2 points 0..aa−1."""
    return [r2_offset(frame)] + [r2_offset(frame * aa + k) for k in range(1, aa)]


def sample_positions(pixel_filter: str, aa: int, passes: int) -> list[tuple[float, float]]:
    """Each distinct sample point of a frame-0 render once, for its AOVs: the box filter's
    jitters (`center` passes all share (0, 0)), else the anti-aliasing positions."""
    if pixel_filter == "box":
        return list(dict.fromkeys(pass_jitter(pixel_filter, k) for k in range(passes)))
    return aa_positions(aa)


def grid_shift(frame: int) -> tuple[float, float]:
    """Where frame ``frame`` puts the grid samplers' grid points inside their cells, in
    cell units from the centre: (0, 0) in frame 0 (docs/conventions.md 6), then the R2 sequence.

    A deterministic sampler (fs, fs-serpentine) renders the same image for the same grid,
    so an accumulation of frames (``fsgl view``) would never improve; with the grid
    points moving through their cells on a low-discrepancy sequence, the average over
    frames is a stratified estimate of the integral rather than of one grid quadrature,
    and approaches ``reference``. A point stays inside its own cell: u in [i/R, (i+1)/R).
    """
    return r2_offset(frame)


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
        self.geometry = SceneGeometry.from_scene(scene)
        self.envmap = EnvironmentMap.load(scene.environment, MapLimits.of(self.ctx))
        # Visibility structures by mode: the BVH (`exact`) now, so that a scene too large
        # for it is refused before the passes are built; the others on first use.
        self._visibility: dict[str, VisibilityStructure] = {}
        check_face_count(self.ctx, len(self.geometry.mesh.faces))  # the G-buffer's limit, before the BVH's
        check_texture_memory(scene.objects)
        self.visibility_structure("exact")
        self.environment = EnvironmentTextures(self.ctx, self.envmap)
        self.gbuffer_pass = GBufferPass(self.ctx, self.loader, self.geometry)
        self.lighting = LightingPass(self.ctx, self.loader, self.environment, self.geometry.shadow_offset(),
                                     glossy=self.geometry.glossy)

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

    def gbuffer(self, camera: Camera | None = None) -> GBuffer:
        """The G-buffer pass's textures for ``camera`` (default: the scene's)."""
        return self.gbuffer_pass.render(camera or self.scene.camera)

    def aovs(self, names: str | Sequence[str], camera: Camera | None = None,
             jitters: Sequence[tuple[float, float]] = ((0.0, 0.0),)) -> dict[str, np.ndarray]:
        """The AOVs ``names`` (fsgl.aovs.AOVS: depth, normal, albedo, position, object) as
        arrays, row 0 = top. One G-buffer pass per sub-pixel jitter, so that a caller that
        jitters its colour passes can pass the same offsets: continuous AOVs are averaged
        over them, `object` is the first jitter's. The default: pixel centres, as render's."""
        camera = camera or self.scene.camera
        self._check_image_size(camera)
        with _out_of_memory_as_error(self.ctx, camera):
            return render_aovs(self.gbuffer_pass.render, camera, names, jitters)

    def visibility_structure(self, mode: str) -> VisibilityStructure:
        """The structure that answers mode ``mode``'s shadow queries, built on first use."""
        if mode not in self._visibility:
            self._visibility[mode] = MODES[check_visibility(mode)].build(
                self.ctx, self.loader, self.geometry, self.visibility_options)
        return self._visibility[mode]

    def render(self, sampler: str = DEFAULT_SAMPLER, spp: int | None = None, grid: tuple[int, int] = DEFAULT_GRID,
               seed: int = DEFAULT_SEED, camera: Camera | None = None,
               progress: ProgressCallback | None = None, pixel_filter: str = "center",
               visibility: str = DEFAULT_VISIBILITY, frame: int = 0, rows_per_draw: int | None = None,
               between_draws: Callable[[], None] | None = None,
               pass_timer: PassTimer | None = None, aa: int = DEFAULT_AA) -> np.ndarray:
        """The image as (H, W, 3) float32 linear radiance.

        ``aa`` (anti-aliasing, docs/conventions.md 4): with N > 1 sub-pixel positions
        (aa_positions), pixels whose N G-buffer samples disagree (fsgl.edges) are shaded
        at each position with ceil(M/N) samples and averaged, a box-filtered pixel; the
        other pixels keep the centre render. ``aa=1`` shades pixel centres only.

        ``pixel_filter="box"`` instead jitters each pass's sample point over the pixel, every
        pixel (for a progressive sampler, a box-filtered image like Mitsuba's); ``aa`` then
        adds nothing and is only checked. ``visibility`` picks the shadow test (fsgl.visibility).

        ``frame`` numbers renders that are to be averaged (``fsgl view`` accumulates
        frames 0, 1, 2, ...): frame k continues the random streams and the reference's
        sequence after the passes of frames 0..k-1, and moves the grid points by
        ``grid_shift(k)``; with aa > 1 it moves the centre passes to R2 point k and the
        edge passes to the next aa positions, so frames integrate every pixel's box.
        Frame 0 is the plain render.

        ``rows_per_draw`` splits each lighting pass into bands of that many image rows,
        one draw each; the image is the same, bit for bit. ``between_draws`` is called
        after each draw (each band, or each pass), once the GPU has finished it: a caller
        that must stay responsive (``fsgl view``) can abandon the render there by
        raising, since a single draw cannot be interrupted.

        ``pass_timer`` (fsgl.pass_timer) adds the seconds of the G-buffer and lighting
        passes (GPU timer queries) and of the image's read-back to the host.

        Args:
            sampler: a registered sampler's name (fsgl.sampling.registry.SAMPLERS);
                default `fs-product`.
            spp: M, the visibility-tested samples per pixel; default: the sampler's
                (32; `reference` 1024, rendered in passes of 64).
            grid: the importance grid, (rows, columns), of the grid samplers; default 16x64.
            seed: the random numbers' seed; the same seed gives the same image.
            camera: the view; default the scene's.
            progress: called as ``progress(done, total)`` after each pass.
            pixel_filter: ``"center"`` (pixel centres) or ``"box"`` (each pass jittered
                over the pixel).
            visibility: the shadow test: ``"exact"``, ``"voxel"`` or ``"cube"``.
            frame: the index of this render among frames to be averaged; 0 is the plain render.
            rows_per_draw: image rows per lighting draw; default: the whole image.
            between_draws: called after each draw, once the GPU has finished it.
            pass_timer: collects the seconds of each pass (fsgl.pass_timer.PassTimer).
            aa: sub-pixel positions of anti-aliased edge pixels; 1 (the default) turns it off.

        Returns:
            The image, (H, W, 3) float32 linear radiance, row 0 = top.

        Raises:
            FsglError: a bad setting (unknown sampler or mode, M too large for the grid,
                an image too large for the driver), in one line that says what to change.
        """
        if pixel_filter not in PIXEL_FILTERS:
            raise FsglError(f"unknown pixel filter {pixel_filter!r}; choose {' or '.join(PIXEL_FILTERS)}")
        if isinstance(frame, bool) or not isinstance(frame, int) or frame < 0:
            raise FsglError(f"frame must be a whole number >= 0, got {frame!r}")
        if rows_per_draw is not None and (isinstance(rows_per_draw, bool) or not isinstance(rows_per_draw, int)
                                          or rows_per_draw < 1):
            raise FsglError(f"rows_per_draw must be a whole number >= 1, got {rows_per_draw!r}")
        aa = check_aa(aa)
        settings = RenderSettings(sampler, spp, tuple(grid), seed, visibility).checked()
        edge_settings = replace(settings, spp=math.ceil(settings.resolved_spp() / aa))
        spec = settings.spec
        camera = camera or self.scene.camera
        self._check_image_size(camera, aa)
        pass_spp, passes = _pass_split(settings)
        edge_spp, edge_passes = _pass_split(edge_settings)
        anti_aliased = aa > 1 and pixel_filter == "center"
        total = passes + ((aa - 1) * edge_passes if anti_aliased else 0)
        timer = pass_timer or _UNTIMED
        structure = self.visibility_structure(settings.visibility)
        with _out_of_memory_as_error(self.ctx, camera), ExitStack() as owned:
            target_texture = self.ctx.texture((camera.width, camera.height), 4, dtype="f4")
            owned.callback(target_texture.release)
            target = self.ctx.framebuffer([target_texture])
            owned.callback(target.release)

            def shade(gbuffer: GBuffer, pass_settings: RenderSettings, pass_spp: int, index: int,
                      jitter: tuple[float, float], mask: moderngl.Texture | None) -> np.ndarray:
                """One lighting pass, in bands, read back: (H, W, 3) float32, row 0 = top."""
                for rows in _bands(camera.height, rows_per_draw):
                    with timer.gpu("lighting"):
                        self.lighting.render(gbuffer, camera, spec, pass_spp, pass_settings, structure,
                                             index, target, jitter, grid_shift(frame), rows, mask)
                    if between_draws is not None:
                        self.ctx.finish()
                        between_draws()
                with timer.wall("readback"):
                    pixels = np.frombuffer(target_texture.read(), np.float32)
                    return pixels.reshape(camera.height, camera.width, 4)[::-1, :, :3]

            kept: list[GBuffer] = []  # released when the render ends, however it ends
            owned.callback(lambda: [g.release() for g in kept])

            def gbuffer_at(jitter: tuple[float, float]) -> GBuffer:
                with timer.gpu("gbuffer"):
                    kept.append(self.gbuffer_pass.render(camera, jitter))
                return kept[-1]

            positions = aa_positions(aa, frame) if anti_aliased else []
            accumulated = np.zeros((camera.height, camera.width, 3), np.float64)
            gbuffer: GBuffer | None = None
            used = (0.0, 0.0)
            for done, index in enumerate(range(frame * passes, (frame + 1) * passes), 1):
                jitter = positions[0] if anti_aliased else pass_jitter(pixel_filter, index)
                if gbuffer is None or jitter != used:
                    if gbuffer is not None:  # the box filter's passes: one G-buffer at a time
                        kept.remove(gbuffer)
                        gbuffer.release()
                    gbuffer, used = gbuffer_at(jitter), jitter
                accumulated += shade(gbuffer, settings, pass_spp, index, jitter, None)
                if progress is not None:
                    progress(done, total)
            image = accumulated / passes
            if anti_aliased:
                # Position 0 is the centre passes' (M samples); positions 1..N-1 add an edge
                # pass each (ceil(M/N) samples), and each position weighs 1/N: the box filter.
                # Their G-buffers are kept from the edge mask to the edge passes: rendering
                # one is mostly vertex work, as dear at 256x192 as the edge passes themselves.
                assert gbuffer is not None
                gbuffers = [gbuffer] + [gbuffer_at(jitter) for jitter in positions[1:]]
                edges = edge_mask([{target: g.read(target) for target in EDGE_TARGETS} for g in gbuffers])
                mask = self.ctx.texture((camera.width, camera.height), 1, edges[::-1].astype(np.uint8).tobytes(),
                                        dtype="f1")
                owned.callback(mask.release)
                edge_sum = np.zeros((int(edges.sum()), 3), np.float64)
                for k in range(1, aa):
                    for p in range(edge_passes):
                        index = EDGE_PASS_BASE + (frame * aa + k) * edge_passes + p
                        if edges.any():
                            edge_sum += shade(gbuffers[k], edge_settings, edge_spp, index, positions[k], mask)[edges]
                        if progress is not None:
                            progress(passes + (k - 1) * edge_passes + p + 1, total)
                image[edges] = (image[edges] + edge_sum / edge_passes) / aa
        image = image.astype(np.float32)
        bad = ~np.isfinite(image)
        if bad.any():  # a renderer bug, never a silent NaN image
            raise FsglError(f"internal error: {int(bad.any(axis=2).sum())} pixels are not finite "
                            f"with sampler {spec.name}")
        return image

    def _check_image_size(self, camera: Camera, aa: int = 1) -> None:
        """Refuse an image the driver cannot render, or that would not fit in memory."""
        w, h = camera.width, camera.height
        info = self.ctx.info
        side = min(int(info["GL_MAX_TEXTURE_SIZE"]), *(int(d) for d in info["GL_MAX_VIEWPORT_DIMS"]))
        if max(w, h) > side:
            raise FsglError(f"a {w}x{h} image is larger than this OpenGL driver renders "
                            f"({side} pixels a side); use a smaller --width/--height")
        software = any(name in str(info.get("GL_RENDERER", "")).lower() for name in SOFTWARE_RENDERERS)
        kept = (aa - 1) * GBUFFER_BYTES_PER_PIXEL if software else 0
        need = w * h * (HOST_BYTES_PER_PIXEL + (DEVICE_BYTES_PER_PIXEL if software else 0) + kept
                        + (aa * EDGE_READ_BYTES_PER_PIXEL if aa > 1 else 0))
        available = available_memory()
        if available is not None and need > available:
            raise FsglError(f"a {w}x{h} image needs about {need / 2**30:.1f} GiB of memory and "
                            f"{available / 2**30:.1f} GiB are available; use a smaller --width/--height")

    def release(self) -> None:
        """Free the GL objects: passes, environment textures, visibility structures."""
        self.lighting.release()
        self.gbuffer_pass.release()
        self.environment.release()
        for structure in self._visibility.values():
            structure.release()
        self._visibility.clear()


def _pass_split(settings: RenderSettings) -> tuple[int, int]:
    """(M per pass, passes) of checked settings: a progressive sampler splits M into equal
    passes; others take M in one pass."""
    total_spp = settings.resolved_spp()
    pass_spp = min(total_spp, REFERENCE_PASS_SPP) if settings.spec.progressive else total_spp
    return pass_spp, math.ceil(total_spp / pass_spp)


def _bands(height: int, rows_per_draw: int | None) -> Iterator[tuple[int, int] | None]:
    """GL window rows (first, count) of each band from the image top; None: all in one."""
    if rows_per_draw is None or rows_per_draw >= height:
        yield None
        return
    for top in range(0, height, rows_per_draw):  # image rows top..top+n-1; GL y counts up
        count = min(rows_per_draw, height - top)
        yield height - top - count, count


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


def render(scene: Scene, sampler: str = DEFAULT_SAMPLER, spp: int | None = None,
           grid: tuple[int, int] = DEFAULT_GRID, seed: int = DEFAULT_SEED,
           ctx: moderngl.Context | None = None, progress: ProgressCallback | None = None,
           pixel_filter: str = "center", visibility: str = DEFAULT_VISIBILITY,
           aovs: str | Sequence[str] | None = None,
           aa: int = DEFAULT_AA) -> np.ndarray | tuple[np.ndarray, dict[str, np.ndarray]]:
    """Render ``scene`` once: (H, W, 3) float32 linear radiance; with ``aovs`` (names of
    fsgl.aovs.AOVS), ``(image, {name: array})``, the AOVs at the colour passes' sample
    points (sample_positions: the anti-aliasing positions, or the box filter's jitters).

    One Renderer is built, used and released: to render a scene more than once, keep a
    Renderer instead.

        image = fsgl.render(fsgl.load_scene("assets/scenes/default.toml"), spp=32)
        image, aovs = fsgl.render(scene, aovs="depth,object")

    Args:
        scene: what to render (fsgl.load_scene makes one from a file, a dict or a model).
        sampler: a registered sampler's name; default `fs-product`.
        spp: M, the visibility-tested samples per pixel; default the sampler's.
        grid: the importance grid, (rows, columns), of the grid samplers; default 16x64.
        seed: the random numbers' seed.
        ctx: a moderngl context to render on; default a new headless one.
        progress: called as ``progress(done, total)`` after each pass.
        pixel_filter: ``"center"`` or ``"box"`` (Renderer.render).
        visibility: the shadow test: ``"exact"``, ``"voxel"`` or ``"cube"``.
        aovs: AOV names (a list or ``"depth,object"``): depth, normal, albedo, position, object.
        aa: sub-pixel positions of anti-aliased edge pixels; 1 turns it off.

    Returns:
        The image; with ``aovs``, the pair ``(image, {name: array})``.
    """
    names = check_aovs(aovs) if aovs is not None else None  # a bad name fails before rendering
    renderer = Renderer(scene, ctx)
    try:
        image = renderer.render(sampler, spp, grid, seed, progress=progress, pixel_filter=pixel_filter,
                                visibility=visibility, aa=aa)
        if names is None:
            return image
        passes = _pass_split(RenderSettings(sampler, spp, tuple(grid), seed, visibility).checked())[1]
        return image, renderer.aovs(names, jitters=sample_positions(pixel_filter, aa, passes))
    finally:
        renderer.release()
