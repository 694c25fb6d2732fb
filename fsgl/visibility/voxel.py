"""`voxel` visibility: the scene voxelised on the GPU into an occupancy pyramid.

Building (once per scene, compute shaders in glsl/visibility/voxel/):

- level 0 is a grid of cubic voxels over the scene's bounds, padded by one voxel,
  ``resolution`` voxels along the longest side; one bit per voxel;
- voxelize.comp marks every voxel a triangle touches (conservative: a triangle/box
  separating-axis test), so a wall of any thinness, even a single quad, leaves a layer
  of voxels without gaps; a cut-out triangle ("mask", "blend") only the voxels where it
  covers the point nearest their centre (the exact mode's coverage tables,
  fsgl/visibility/bvh_alpha.py; "blend" at coverage one half), so holes wider than a voxel
  let light through;
- downsample.comp builds levels 1, 2, ... up to one cell: a cell is occupied when any
  of its eight children is (a max pyramid of occupancy).

Marching (glsl/visibility/voxel.glsl) skips empty space at the coarsest empty level
and visits every level-0 voxel on the ray's path, so no occupied voxel is jumped over.
Self-shadowing acne is avoided by starting the ray ``NORMAL_OFFSET_VOXELS`` voxels out
along the geometric normal: the voxels that the point's own (locally flat) surface
marks all lie within one voxel diagonal of the point. That offset is what the mode
gets wrong: occluders nearer than it to a surface (contact shadows) shrink or vanish,
and an occluder thinner than it, floating within it above a surface, is passed over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_VOXEL_BITS, BINDING_VOXELIZE_JOBS, BINDING_VOXELIZE_TRIANGLES
from fsgl.gl.uniforms import set_uniform
from fsgl.visibility.bvh_alpha import CoverageTables
from fsgl.visibility.interface import DEFAULT_VOXEL_RESOLUTION, VisibilityOptions

MAX_LEVELS = 16          # glsl/visibility/voxel_grid.glsl: VOXEL_MAX_LEVELS
JOB_COLUMNS = 1024       # glsl/visibility/voxel/voxelize.comp: VOXEL_JOB_COLUMNS columns per invocation
VOXEL_SLACK = 1e-3       # glsl/visibility/voxel/voxelize.comp: boxes grow by this, in voxels
LOCAL_SIZE = 64          # both compute shaders' local_size_x
# At most this many level-0 voxels (16 MiB of bits): a flat scene like the default one
# (48 x 1 x 48) gets DEFAULT_VOXEL_RESOLUTION along its long sides, a cubic one 512^3.
MAX_VOXELS = 2**27
TRIANGLE_BYTES = 48      # voxelize.comp: 3 vec4 per triangle
JOB_BYTES = 8            # voxelize.comp: a uvec2 per job
NORMAL_OFFSET_VOXELS = 1.75  # one voxel diagonal (sqrt 3) and the voxeliser's slack: see the module docstring
# The layout's uniforms (glsl/visibility/voxel_grid.glsl, voxel.glsl) that each program
# reads, all of them required: a program that queries the grid (the lighting pass) reads
# every one; the build passes read only these.
QUERY_UNIFORMS = ("voxel_origin", "voxel_size", "voxel_dims", "voxel_levels", "voxel_normal_offset")
VOXELIZE_UNIFORMS = ("voxel_origin", "voxel_size", "voxel_dims")
DOWNSAMPLE_UNIFORMS = ("voxel_dims",)


def build(ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry,
          options: VisibilityOptions) -> VoxelGrid:
    """The mode's structure (fsgl.visibility): the scene's occupancy pyramid on ``ctx``."""
    return VoxelGrid.build(ctx, loader, geometry, options.voxel_resolution)


@dataclass(frozen=True)
class VoxelLayout:
    """Where the voxels are and where each pyramid level's bits start."""

    origin: tuple[float, float, float]  # world position of the grid's corner
    size: float                         # world edge of a level-0 voxel
    dims: tuple[int, int, int]          # level-0 voxels along x, y, z
    level_offsets: tuple[int, ...]      # first bit of each level, 32-bit aligned
    words: int                          # uint32 words of the whole pyramid

    @staticmethod
    def for_bounds(bounds: np.ndarray, resolution: int) -> "VoxelLayout":
        if isinstance(resolution, bool) or not isinstance(resolution, int) or not 1 <= resolution <= 4096:
            raise FsglError(f"the voxel resolution must be a whole number from 1 to 4096, got {resolution!r}")
        lo, hi = np.asarray(bounds, np.float64)
        extent = hi - lo
        size = max(float(extent.max()), 1e-6) / resolution
        while True:  # coarser until the grid fits the budget (a cubic scene: 512^3)
            dims = tuple(int(math.ceil(e / size - 1e-9)) + 2 for e in extent)  # + a voxel of padding per side
            if math.prod(dims) <= MAX_VOXELS:
                break
            size *= max(1.01, (math.prod(dims) / MAX_VOXELS) ** (1 / 3))
        origin = tuple(float(x) for x in lo - size)
        levels = min(MAX_LEVELS, 1 + max(0, math.ceil(math.log2(max(dims)))))
        offsets, word = [], 0
        for level in range(levels):
            offsets.append(32 * word)
            word += level_words(dims, level)
        return VoxelLayout(origin, size, dims, tuple(offsets), word)  # type: ignore[arg-type]

    @property
    def levels(self) -> int:
        return len(self.level_offsets)


def level_dims(dims: tuple[int, int, int], level: int) -> tuple[int, int, int]:
    """Cells per axis of pyramid level ``level`` (rounded up, as voxel_grid.glsl does)."""
    step = 1 << level
    return tuple((d + step - 1) // step for d in dims)  # type: ignore[return-value]


def level_words(dims: tuple[int, int, int], level: int) -> int:
    """uint32 words of one level: every row (fixed y, z) starts a word (voxel_grid.glsl)."""
    x, y, z = level_dims(dims, level)
    return (x + 31) // 32 * y * z


class VoxelGrid:
    """The occupancy pyramid in one storage buffer; bind() serves voxel.glsl."""

    def __init__(self, layout: VoxelLayout, bits: moderngl.Buffer) -> None:
        self.layout = layout
        self.bits = bits

    @staticmethod
    def build(ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry,
              resolution: int = DEFAULT_VOXEL_RESOLUTION) -> "VoxelGrid":
        layout = VoxelLayout.for_bounds(geometry.bounds, resolution)
        limit = int(ctx.info.get("GL_MAX_SHADER_STORAGE_BLOCK_SIZE") or 0)
        if limit and layout.words * 4 > limit:
            raise FsglError(f"{'x'.join(map(str, layout.dims))} voxels need {layout.words * 4 / 2**20:.0f} MiB, "
                            f"more than this OpenGL driver's {limit / 2**20:.0f} MiB storage blocks; "
                            f"use a lower voxel resolution")
        bits = ctx.buffer(reserve=layout.words * 4)
        bits.clear()
        grid = VoxelGrid(layout, bits)
        grid._voxelize(ctx, loader, geometry)
        grid._build_pyramid(ctx, loader)
        return grid

    def _voxelize(self, ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry) -> None:
        if geometry.is_empty:
            return
        # In batches whose triangles and jobs each fit one storage block of the driver
        # (llvmpipe: 128 MiB, 2.8M triangles): marking voxels is order-independent.
        limit = int(ctx.info.get("GL_MAX_SHADER_STORAGE_BLOCK_SIZE") or 0) or 2**62
        per_batch, jobs_per_batch = limit // TRIANGLE_BYTES, limit // JOB_BYTES
        coverage = CoverageTables.for_context(ctx, geometry)
        # The context's program: not released here.
        program = loader.compute("visibility/voxel/voxelize.comp", {"VOXEL_ALPHA": int(coverage is not None)})
        self.bind(program, VOXELIZE_UNIFORMS)
        tables = coverage.upload(ctx) if coverage is not None else None
        try:
            if tables is not None:
                tables.bind()
            self._voxelize_batches(ctx, program, geometry.triangles, coverage, per_batch, jobs_per_batch)
        finally:
            if tables is not None:
                tables.release()

    def _voxelize_batches(self, ctx: moderngl.Context, program: moderngl.ComputeShader, world: np.ndarray,
                          coverage: CoverageTables | None, per_batch: int, jobs_per_batch: int) -> None:
        for first in range(0, len(world), per_batch):
            batch = world[first:first + per_batch]
            triangles = np.zeros((len(batch), 3, 4), np.float32)
            triangles[:, :, :3] = batch
            if coverage is not None:  # 1 + the cut-out record, 0 opaque (voxelize.comp)
                triangles[:, 0, 3] = coverage.triangle_records[first:first + len(batch)]
            jobs = self._jobs(batch)
            for job_first in range(0, len(jobs), jobs_per_batch):
                buffers = [ctx.buffer(triangles), ctx.buffer(jobs[job_first:job_first + jobs_per_batch])]
                try:
                    buffers[0].bind_to_storage_buffer(BINDING_VOXELIZE_TRIANGLES)
                    buffers[1].bind_to_storage_buffer(BINDING_VOXELIZE_JOBS)
                    _dispatch(ctx, program, min(jobs_per_batch, len(jobs) - job_first), "first_job", "job_count")
                finally:
                    for buffer in buffers:
                        buffer.release()

    def _jobs(self, triangles: np.ndarray) -> np.ndarray:
        """(J, 2) uint32 jobs (triangle, k) for voxelize.comp: as many per triangle as
        JOB_COLUMNS-column parts its bounding box has along its plane's dominant axis
        (over-counted: the largest face of the box, a voxel more per axis, so that float
        rounding on the GPU never leaves a part without a job)."""
        local = (triangles.astype(np.float64) - np.asarray(self.layout.origin)) / self.layout.size
        dims = np.asarray(self.layout.dims)
        lo = np.clip(np.floor(local.min(axis=1) - VOXEL_SLACK) - 1, 0, dims - 1)
        hi = np.clip(np.floor(local.max(axis=1) + VOXEL_SLACK) + 1, 0, dims - 1)
        size = hi - lo + 1
        faces = np.max([size[:, 0] * size[:, 1], size[:, 1] * size[:, 2], size[:, 0] * size[:, 2]], axis=0)
        parts = np.ceil(faces / JOB_COLUMNS).astype(np.int64)
        triangle = np.repeat(np.arange(len(parts), dtype=np.int64), parts)
        k = np.arange(len(triangle)) - np.repeat(np.cumsum(parts) - parts, parts)
        return np.stack([triangle, k], axis=1).astype(np.uint32)

    def _build_pyramid(self, ctx: moderngl.Context, loader: ShaderLoader) -> None:
        program = loader.compute("visibility/voxel/downsample.comp")  # the context's: not released here
        self.bind(program, DOWNSAMPLE_UNIFORMS)
        for level in range(1, self.layout.levels):
            program["level"].value = level
            _dispatch(ctx, program, level_words(self.layout.dims, level), "first_word", "word_count")

    uses_shadow_offset = False  # rays start a voxel off the surface instead (NORMAL_OFFSET_VOXELS)

    @property
    def defines(self) -> dict[str, int]:
        return {}  # read through uniforms only

    def bind(self, program: moderngl.Program | moderngl.ComputeShader,
             uniforms: tuple[str, ...] = QUERY_UNIFORMS) -> None:
        """Bind the occupancy bits and set the layout's ``uniforms``, each of which the
        program must have: by default those of a program that queries the grid."""
        layout = self.layout
        self.bits.bind_to_storage_buffer(BINDING_VOXEL_BITS)
        values = {"voxel_origin": layout.origin, "voxel_size": layout.size, "voxel_dims": layout.dims,
                  "voxel_levels": layout.levels, "voxel_normal_offset": NORMAL_OFFSET_VOXELS}
        for name in uniforms:
            set_uniform(program, name, values[name])
        if "voxel_level_offset" in program:
            offsets = np.zeros(MAX_LEVELS, np.uint32)
            offsets[:layout.levels] = layout.level_offsets
            uniform = program["voxel_level_offset"]  # the compiler may trim the array to what is read
            uniform.write(offsets[:uniform.array_length].tobytes())

    def occupancy(self, level: int = 0) -> np.ndarray:
        """Pyramid level ``level`` as a bool array indexed [x, y, z] (for tests and tools)."""
        x, y, z = level_dims(self.layout.dims, level)
        start = self.layout.level_offsets[level] // 32
        words = np.frombuffer(self.bits.read(), np.uint32)[start:start + level_words(self.layout.dims, level)]
        bits = np.unpackbits(words.view(np.uint8), bitorder="little").reshape(z, y, -1)[:, :, :x]
        return bits.astype(bool).transpose(2, 1, 0)

    def release(self) -> None:
        self.bits.release()


def _dispatch(ctx: moderngl.Context, program: moderngl.ComputeShader, count: int,
              first_name: str, count_name: str) -> None:
    """Run ``program`` once per item in chunks the driver's work-group limit allows,
    each chunk told its first item and size through two uniforms."""
    max_groups = 65535  # the least GL_MAX_COMPUTE_WORK_GROUP_COUNT[0] that GL 4.3 allows
    chunk = max_groups * LOCAL_SIZE
    for first in range(0, count, chunk):
        size = min(chunk, count - first)
        program[first_name].value = first
        program[count_name].value = size
        program.run(group_x=(size + LOCAL_SIZE - 1) // LOCAL_SIZE)
        ctx.memory_barrier()
