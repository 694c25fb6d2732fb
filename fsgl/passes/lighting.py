"""Lighting pass: per pixel, the selected sampler's estimate of direct environment light,
plus the punctual lights' (fsgl.lights)."""

from __future__ import annotations


import moderngl
import numpy as np

from fsgl.cdf_guide import cdf_guides
from fsgl.emitters import emitter_samples
from fsgl.envmap import EnvironmentMap, SamplingTables
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import (BINDING_LIGHTS, TEXTURE_UNITS, UNIT_EDGE_MASK, UNIT_ENV_CONDITIONAL, UNIT_ENV_GUIDES,
                              UNIT_ENV_IMPORTANCE, UNIT_ENV_MARGINAL, UNIT_ENV_PRODUCT, UNIT_ENV_TEXELS)
from fsgl.gl.shaders import IncludeFile
from fsgl.gl.buffer_textures import BufferTexture
from fsgl.gl.texel_textures import texel_texture
from fsgl.gl.uniforms import set_uniform
from fsgl.lights import Light, light_records
from fsgl.product_tables import BlockSummary, ProductTables, cached_product_tables
from fsgl.passes.camera_uniforms import set_camera_uniforms
from fsgl.shared_constants import CDF_GUIDE_CELLS
from fsgl.passes.gbuffer import GBuffer
from fsgl.passes.gbuffer_layout import LAYOUT
from fsgl.passes.pixel_mask import FULLSCREEN_CORNERS, PixelMask
from fsgl.scene import Camera
from fsgl.settings import RenderSettings
from fsgl.texture_atlas import AtlasBuffers
from fsgl.pass_plan import LightingPassPlan, grid_shift
from fsgl.visibility import VisibilityStructure, visibility_defines

# fs-product's tables that every program of it reads; a diffuse-only one reads no light blocks.
DIFFUSE_TABLES = ("row_cdfs", "row_guides", "column_guides", "block_cdfs", "block_guides")
UPLOAD_BAND_TEXELS = 1 << 20  # the RGBA texture is written in bands of this many texels (16 MiB)


def table_texture(ctx: moderngl.Context, array: np.ndarray) -> BufferTexture:
    """A float32 table as an R32F buffer texture, entry i at texel i, read with texelFetch
    (glsl/lighting/env_sampling.glsl: table_entry; fsgl/gl/buffer_textures.py says why)."""
    return BufferTexture(ctx, np.asarray(array, np.float32).ravel(), 1, "an environment sampling table")


class EnvironmentTextures:
    """The map as an RGBA32F buffer texture plus its importance-sampling tables as R32F ones.

    Beyond the radiance, the host holds the float32 tables and one band of RGBA texels at a
    time (SamplingTables.of, rgba_texture): the GL calls read the numpy arrays in place.
    fs-product's tables (fsgl.product_tables) are built the first time a program reads them."""

    def __init__(self, ctx: moderngl.Context, envmap: EnvironmentMap) -> None:
        self.ctx = ctx
        tables = SamplingTables.of(envmap)
        self.radiance = envmap.radiance
        self.block_summary = BlockSummary.of(tables)  # all fs-product's tables need of these
        self._product: tuple[ProductTables, BufferTexture, dict[str, int]] | None = None
        # alpha: the sampling density at the texel, interpolated with the radiance (glsl/lighting/env_sampling.glsl).
        self.texture = rgba_texture(ctx, envmap.radiance, tables.node_pdf)
        importance = envmap.importance_map()  # alpha unused
        self.importance = rgba_texture(ctx, importance, np.zeros(importance.shape[:2], np.float32))
        self.size = (envmap.width, envmap.height)
        self.importance_size = (int(importance.shape[1]), int(importance.shape[0]))
        # The guides of env's searches (fsgl/cdf_guide.py): the marginal's, then each row's.
        guides = np.empty((len(tables.marginal_cdf), CDF_GUIDE_CELLS + 1), np.float32)
        cdf_guides(tables.marginal_cdf, out=guides[:1])
        cdf_guides(tables.conditional_cdf, out=guides[1:])
        self.tables = {unit: table_texture(ctx, array)
                       for unit, array in ((UNIT_ENV_MARGINAL, tables.marginal_cdf),
                                           (UNIT_ENV_CONDITIONAL, tables.conditional_cdf),
                                           (UNIT_ENV_GUIDES, guides))}
        self.turn(envmap)

    def turn(self, envmap: EnvironmentMap) -> None:
        """Take ``envmap``'s rotation: the same map turned needs only a new world-to-map matrix."""
        # Column-major for GLSL: the transpose of the row-major numpy matrix.
        self.world_to_local = envmap.world_to_local().T.astype("f4").tobytes()

    def bind(self, program: moderngl.Program) -> None:
        self.texture.use(UNIT_ENV_TEXELS)
        set_uniform(program, "env_size", self.size)
        self.importance.use(UNIT_ENV_IMPORTANCE)
        set_uniform(program, "env_importance_size", self.importance_size, optional=True)  # only fs-mis reads it
        if "env_world_to_local" in program:
            program["env_world_to_local"].write(self.world_to_local)
        for unit, table in self.tables.items():
            table.use(unit)
        if "product_bins" in program:
            if self._product is None:
                product = cached_product_tables(self.block_summary, self.radiance)
                self._product = product, table_texture(self.ctx, product.packed()), product.offsets()
            product, table, offsets = self._product
            table.use(UNIT_ENV_PRODUCT)
            set_uniform(program, "product_blocks", product.blocks)
            set_uniform(program, "product_bins", product.bins)
            set_uniform(program, "product_row_stride", product.row_stride)
            for name, offset in offsets.items():
                set_uniform(program, f"product_{name}", offset, optional=name not in DIFFUSE_TABLES)

    def release(self) -> None:
        self.texture.release()
        self.importance.release()
        for table in self.tables.values():
            table.release()
        if self._product is not None:
            self._product[1].release()


def rgba_texture(ctx: moderngl.Context, rgb: np.ndarray, alpha: np.ndarray,
                 band_rows: int | None = None) -> BufferTexture:
    """An RGBA32F buffer texture of (H, W, 3) ``rgb`` and (H, W) ``alpha``, texel (row r,
    column c) at r W + c (glsl/common/envmap.glsl: env_texel), not padded: the shader is
    told the map's size.

    Written ``band_rows`` rows at a time (about UPLOAD_BAND_TEXELS texels by default) from
    one reused RGBA band, so that the RGBA texels (16 bytes each, 2 GiB for 16384 × 8192)
    are never all in host memory."""
    h, w = alpha.shape
    band = band_rows or max(1, UPLOAD_BAND_TEXELS // w)
    texture = BufferTexture(ctx, None, 4, "the environment map", pad=False, items=h * w)
    rgba = np.empty((min(band, h), w, 4), np.float32)
    for first in range(0, h, band):
        rows = rgba[:min(band, h - first)]
        rows[..., :3] = rgb[first:first + band]
        rows[..., 3] = alpha[first:first + band]
        texture.write(rows, first * w)
    return texture


class LightingPass:
    def __init__(self, ctx: moderngl.Context, loader: ShaderLoader, environment: EnvironmentTextures,
                 cube_shadow_offset: float, glossy: bool = False, lights: tuple[Light, ...] = (),
                 emitters: AtlasBuffers | None = None) -> None:
        self.ctx = ctx
        # GLOSSY_MATERIALS = 0 compiles the Lambertian BSDF alone (glsl/materials/bsdf.glsl):
        # a scene of diffuse objects pays nothing for the other kinds.
        self.glossy = glossy
        self.loader = loader
        self.environment = environment
        self.cube_shadow_offset = cube_shadow_offset  # the cube mode's (exact rays: G-buffer material.w)
        # Extra #defines for every program, e.g. the regression suite's planted faults
        # (FSGL_PLANT_*); part of the program cache key, so a change recompiles.
        self.extra_defines: dict[str, int] = {}
        self._programs: dict[tuple, tuple[moderngl.Program, moderngl.VertexArray]] = {}
        self._no_mask = texel_texture(ctx, 1, 1, 1, "f1", b"\x01")  # the mask's format and kind of size
        self._fullscreen = ctx.buffer(FULLSCREEN_CORNERS.tobytes())
        # LIGHT_COUNT is compiled in: a scene without lights runs no light code at all.
        self.light_count = len(lights)
        self._lights = ctx.buffer(light_records(lights)) if lights else None
        # EMITTERS likewise: emissive surfaces light the others (fsgl/emitters.py), its tables
        # owned (and released) here.
        self.emitters = emitters

    def _program(self, settings: RenderSettings, spp: int,
                 visibility: VisibilityStructure) -> tuple[moderngl.Program, moderngl.VertexArray]:
        sampler = settings.spec
        # Only what the sampler's GLSL reads, so that programs differ only where it does.
        compiled = {**({"SPP": spp} if sampler.compiles_spp else {}),  # else the uniform pass_spp
                    **({"GRID_R1": settings.grid[0], "GRID_R2": settings.grid[1]} if sampler.reads_grid else {})}
        key = (sampler.name, tuple(compiled.items()), settings.visibility,
               tuple(sorted(visibility.defines.items())), tuple(sorted(self.extra_defines.items())))
        if key not in self._programs:
            defines = {"SAMPLER_GLSL": IncludeFile(sampler.glsl), "GRID_SAMPLER": sampler.uses_grid,
                       "GRID_STREAM": f"{sampler.stream or 0}u", **compiled, "GLOSSY_MATERIALS": int(self.glossy),
                       "LIGHT_COUNT": self.light_count, "EMITTERS": int(self.emitters is not None),
                       **visibility_defines(settings.visibility), **visibility.defines, **self.extra_defines}
            program = self.loader.program("lighting/lighting.vert", "lighting/lighting.frag", defines)
            self._programs[key] = (program, self.ctx.vertex_array(program, [(self._fullscreen, "2f", "corner")]))
        return self._programs[key]

    def render(self, gbuffer: GBuffer, camera: Camera, settings: RenderSettings, lighting: LightingPassPlan,
               visibility: VisibilityStructure, target: moderngl.Framebuffer, rows: tuple[int, int] | None = None,
               mask: PixelMask | None = None) -> None:
        """Shade ``target`` by pass ``lighting`` of a render with ``settings``, or only its GL
        window rows ``rows`` = (first, count) (a scissor); with ``mask``, only its pixels."""
        sampler = settings.spec
        program, vao = self._program(settings, lighting.spp, visibility)
        # The edge mask is a uniform, not a define: the centre and the edge passes of a
        # render share one program. Unmasked, the unit holds a 1x1 texture it never reads.
        (mask.texture if mask is not None else self._no_mask).use(UNIT_EDGE_MASK)
        set_uniform(program, "edge_mask", UNIT_EDGE_MASK)
        set_uniform(program, "edge_masked", mask is not None)
        set_uniform(program, "transparent_background", settings.background == "transparent")
        for gtarget in LAYOUT:
            unit = TEXTURE_UNITS[gtarget.unit_name]
            gbuffer.textures[gtarget.name].use(unit)
            # A diffuse-only program (GLOSSY_MATERIALS 0) reads no material parameters.
            set_uniform(program, f"gbuffer_{gtarget.name}", unit, optional=gtarget.name in ("material", "specular") and not self.glossy)
        self.environment.bind(program)
        if self._lights is not None:
            self._lights.bind_to_storage_buffer(BINDING_LIGHTS)
        if self.emitters is not None:
            self.emitters.bind()
            set_uniform(program, "emitter_count", self.emitters.count)
            set_uniform(program, "emitter_samples", emitter_samples(lighting.spp))
        visibility.bind(program)
        set_camera_uniforms(program, camera)
        jitter = lighting.jitter
        set_uniform(program, "image_size", (camera.width, camera.height))
        set_uniform(program, "pixel_jitter", (jitter[0], -jitter[1]))  # GL window y points up
        # Required where every variant reads them: a sampler that is not random (fs,
        # fs-serpentine) reads no seed, nor a pass index but with cube visibility; one that
        # uses no grid no grid shift; a structure says whether it reads the shadow offset.
        set_uniform(program, "pass_spp", lighting.spp, optional=sampler.compiles_spp)  # a constant there
        set_uniform(program, "seed", settings.seed & 0xFFFFFFFF, optional=not sampler.random)
        set_uniform(program, "pass_index", lighting.index, optional=not sampler.random)
        set_uniform(program, "grid_shift", grid_shift(settings.frame), optional=not sampler.uses_grid)
        set_uniform(program, "shadow_offset", self.cube_shadow_offset, optional=not visibility.uses_shadow_offset)
        target.scissor = None if rows is None else (0, rows[0], camera.width, rows[1])
        target.use()
        self.ctx.enable_only(moderngl.NOTHING)  # no blending, depth test or culling, whoever set them
        try:
            if mask is None:
                vao.render(moderngl.TRIANGLES, vertices=3)
            elif mask.corners is not None:  # its tiles alone: the pixels outside them cost nothing
                tiles = self.ctx.vertex_array(program, [(mask.corners, "2f", "corner")])
                try:
                    tiles.render(moderngl.TRIANGLES, vertices=mask.vertices)
                finally:
                    tiles.release()
        finally:
            target.scissor = None  # the scissor test is global GL state: off for whoever draws next

    def release(self) -> None:
        self._no_mask.release()
        self._fullscreen.release()
        if self._lights is not None:
            self._lights.release()
        if self.emitters is not None:
            self.emitters.release()
        for _, vao in self._programs.values():
            vao.release()  # the programs are the context's (fsgl.gl.shaders)
        self._programs.clear()
