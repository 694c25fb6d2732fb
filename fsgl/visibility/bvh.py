"""`exact` visibility: a bounding volume hierarchy built on the CPU, traversed in GLSL.

Build (``build_bvh``): fsgl/visibility/bvh_build.py gives the topology (an SAH tree over
Morton-code clusters on top, Morton splits inside them: HLBVH), vectorised with numpy, with
Python loops over tree levels only; ranges of at most ``LEAF_SIZE`` triangles become
leaves. Here the boxes are computed bottom-up, level by level, and the nodes are stored in
depth-first order. Depth bound: no interior node is deeper than ``MAX_DEPTH`` (root = 0;
bvh_build.py says how). The traversal pushes at most one sibling per level, so its stack
of ``BVH_STACK_SIZE = MAX_DEPTH + 1`` entries never overflows (its top 4 entries live in
variables, the rest in an array: glsl/visibility/bvh.glsl, BvhStack).

GPU layout: two buffer textures read with texelFetch (fsgl/gl/buffer_textures.py), an
item's texels one after another: the nodes RGBA32UI, the triangles RGBA32F (integers bit for bit,
``intBitsToFloat``). Textures, not storage buffers: llvmpipe fetches a storage buffer lane
by lane, a texel with one gather for all 8 lanes, and shadow rays run 1.3-1.8x as fast
(tools/bench_bvh.py, docs/guide/benchmarks.md); buffer textures, not 2D ones of 4096 texels
a row (with the sampling tables: 0.82-0.87x the lighting pass's time, docs/guide/benchmarks.md).

``nodes`` (unit ``UNIT_BVH_NODES``): 2 texels per interior node, node 0 the root, one per
child: its box quantised to 16 bits a plane on the scene's grid, and its reference::

    texel 2i + k = (lo.x | lo.y << 16, lo.z | hi.x << 16, hi.y | hi.z << 16, ref_k)

A grid coordinate q stands for ``grid_origin + q * grid_step`` (per axis, float32; the
shader's uniforms ``bvh_grid_origin``, ``bvh_grid_step``). The grid spans the scene's box
in ``GRID_SPAN`` steps, or in fewer where 8 float32 ulps of its coordinates exceed a step,
and a box is rounded outward by one more step: every plane origin + q * step (exact)
lies a step outside the child's true box, and the shader's distances to the planes
(glsl/visibility/bvh.glsl: bvh_slabs, one multiply-add a plane) are widened by a bound
of their rounding, so no ray misses a box it touches. Half the
fetches and the memory of float boxes (4 texels a node): 1.1x the shadow rays per second
(tools/bench_bvh.py). The boxes grow by 1 to 2 steps a side (of the default scene's 48 m
ground: 0.7 to 1.5 mm).

``ref >= 0`` is an interior node; ``ref < 0`` (as int32) is a leaf: ``~ref = first <<
LEAF_COUNT_BITS | (count - 1)``, triangles ``first .. first + count - 1``. Every node has two
children: a one-triangle scene has that triangle's leaf twice; the empty scene is that of
one dummy triangle with three equal vertices (moderngl refuses zero-sized buffers), which no
ray hits.

``triangles`` (unit ``UNIT_BVH_TRIANGLES``): 12 words (3 texels) per triangle, in leaf order,
ready for Möller–Trumbore::

    [12j + 0:4] = v0.xyz, original index     [12j + 4:8] = v1 - v0, coverage     [12j + 8:12] = v2 - v0, 0

``coverage`` is 0 for an opaque triangle, else 1 + its record in the cut-out tables
(fsgl/visibility/bvh_alpha.py), read where the program has BVH_ALPHA.

Degenerate triangles (``degenerate_triangles``) get zero edges: their determinant is then
exactly 0 for every ray, and the shader rejects them.

Size: a buffer texture has at most GL_MAX_TEXTURE_BUFFER_SIZE texels (llvmpipe: 2^27), and
its texel count is never a power of two (one shader variant for every scene). llvmpipe's
buffer textures thus hold the BVH of 44M triangles (the triangle texture, 3 texels per
triangle, fills first); a scene above that is refused with a one-line error before its BVH
is built (``check_triangle_count``). (The Renderer stops a scene at 8.4M first: the
G-buffer's face normals, 16 bytes each, must fit one storage block, fsgl/passes/gbuffer.py.)

GLSL side: ``glsl/visibility/bvh.glsl``. Its ``BVH_STACK_SIZE`` and ``BVH_LEAF_COUNT_BITS``
must equal the constants here (a test checks); the texture units are fsgl/gl/bindings.py's.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader, buffer_textures
from fsgl.gl.bindings import UNIT_BVH_NODES, UNIT_BVH_TRIANGLES
from fsgl.gl.buffer_textures import BufferTexture
from fsgl.gl.uniforms import set_uniform
from fsgl.texture_atlas import AtlasBuffers
from fsgl.visibility.bvh_alpha import CoverageTables
from fsgl.visibility.bvh_build import Level, half_area, split_levels
from fsgl.visibility.interface import VisibilityOptions

BVH_STACK_SIZE = 32       # glsl/visibility/bvh.glsl: entries of the traversal stack
LEAF_COUNT_BITS = 3       # glsl/visibility/bvh.glsl: a leaf reference packs count - 1 in 3 bits
MAX_DEPTH = BVH_STACK_SIZE - 1  # of an interior node (root = 0)
# Measured on llvmpipe (soups and spheres of 10k to 1M triangles): leaves of 2, 4 and 8
# trace within the ~10% noise of each other, 1 is up to 25% slower on meshes.
LEAF_SIZE = 4
MAX_TRIANGLES = 1 << (31 - LEAF_COUNT_BITS)  # a leaf reference must fit in an int32
assert LEAF_SIZE <= 1 << LEAF_COUNT_BITS

# A triangle is degenerate when |e1 x e2| <= this * |e1| |e2|, i.e. the sine of its
# angle is below float32 resolution: its normal (and Möller–Trumbore's determinant)
# is rounding noise.
DEGENERATE_SINE = 1e-7
TRIANGLE_BYTES = 48       # 12 float32 words per stored triangle (the module docstring; tested)
NODE_BYTES = 32           # 8 uint32 words per interior node
TEXEL_BYTES = 16          # RGBA32F, RGBA32UI
GRID_SPAN = 65530         # grid steps across the scene's box (a plane is 16 bits, with margins)
GRID_MIN_STEP = 1e-30     # a flat axis' step: a normal float32, so that no driver flushes it
TEXELS_PER_TRIANGLE = TRIANGLE_BYTES // TEXEL_BYTES
# The most texels of one BVH texture even where the driver allows more; None: the driver's
# limit alone. Tests lower it to refuse a small scene.
TEXELS_CAP: int | None = None


def max_texels(ctx: moderngl.Context) -> int:
    """The most texels of one BVH texture on ``ctx``."""
    return min(limit for limit in (buffer_textures.max_texels(ctx), TEXELS_CAP) if limit)


@dataclass(frozen=True, eq=False)
class BvhTextures:
    """The BVH's two textures on one GL context, and its cut-out surfaces' coverage tables
    where the scene has any (fsgl/visibility/bvh_alpha.py)."""

    nodes: BufferTexture
    triangles: BufferTexture
    grid: BoxGrid  # of the nodes' box planes (module docstring)
    coverage: AtlasBuffers | None = None
    uses_shadow_offset = False  # rays start their triangle's own offset off it (G-buffer material.w)

    @property
    def defines(self) -> dict[str, int]:
        """BVH_ALPHA: whether hits test their coverage (a scene with cut-out materials)."""
        return {"BVH_ALPHA": int(self.coverage is not None)}

    def bind(self, program: moderngl.Program | moderngl.ComputeShader) -> None:
        """Bind at the fixed texture units that glsl/visibility/bvh.glsl declares, and set
        ``program``'s grid uniforms."""
        self.nodes.use(UNIT_BVH_NODES)
        self.triangles.use(UNIT_BVH_TRIANGLES)
        set_uniform(program, "bvh_grid_origin", tuple(map(float, self.grid.origin)))
        set_uniform(program, "bvh_grid_step", tuple(map(float, self.grid.step)))
        if self.coverage is not None:
            self.coverage.bind()

    def release(self) -> None:
        self.nodes.release()
        self.triangles.release()
        if self.coverage is not None:
            self.coverage.release()


@dataclass(frozen=True, eq=False)
class Bvh:
    """GPU-ready arrays (layout in the module docstring) and a few statistics."""

    nodes: np.ndarray      # (max(1, I), 2, 4) uint32, I interior nodes
    triangles: np.ndarray  # (max(1, F), 3, 4) float32, in leaf order
    triangle_count: int    # F; 0 for the empty scene (whose buffer holds a dummy)
    depth: int             # of the deepest interior node (root = 0), <= MAX_DEPTH
    grid: BoxGrid          # of the nodes' quantised boxes

    @property
    def node_count(self) -> int:
        return len(self.nodes)

    @property
    def is_empty(self) -> bool:
        return self.triangle_count == 0

    @property
    def refs(self) -> np.ndarray:
        """(I, 2) int32 packed child references (see the module docstring)."""
        return self.nodes[:, :, 3].view(np.int32)

    @property
    def child_boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """(I, 2, 3) float32 lower and upper corners of each node's two children, as the
        shader reconstructs them from the grid."""
        words = self.nodes[:, :, :3]
        planes = np.stack([words & 0xFFFF, words >> 16], axis=-1).reshape(len(words), 2, 6)
        return self.grid.corners(planes[..., :3]), self.grid.corners(planes[..., 3:])

    def sah_cost(self) -> float:
        """The surface area heuristic with unit costs: the expected number of node visits
        and triangle tests of a ray that crosses the root's box (a node's or triangle's
        chance to be reached is its box's area over the root's). Lower is a better tree."""
        lo, hi = (corner.astype(np.float64) for corner in self.child_boxes)
        refs = self.refs
        tests = np.where(refs >= 0, 1, ((~refs) & ((1 << LEAF_COUNT_BITS) - 1)) + 1)
        root_area = half_area(lo[0].min(axis=0), hi[0].max(axis=0))
        return float(1.0 + (tests * half_area(lo, hi)).sum() / max(root_area, 1e-300))

    @property
    def triangle_ids(self) -> np.ndarray:
        """(max(1, F),) int32 original index of each stored triangle."""
        return self.triangles[:, 0, 3].view(np.int32)

    def upload(self, ctx: moderngl.Context, coverage: CoverageTables | None = None) -> BvhTextures:
        """Copy both arrays into buffer textures on ``ctx`` (and ``coverage``'s tables, whose
        records this BVH was built with); bind them with ``bind()``."""
        limit = max_texels(ctx)
        nodes = BufferTexture(ctx, self.nodes.reshape(-1), 4, "the scene's BVH nodes", limit)
        try:
            triangles = BufferTexture(ctx, self.triangles.reshape(-1), 4, "the scene's BVH triangles", limit)
        except BaseException:
            nodes.release()
            raise
        return BvhTextures(nodes, triangles, self.grid, coverage.upload(ctx) if coverage is not None else None)


def build(ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry,
          options: VisibilityOptions) -> BvhTextures:
    """The mode's structure (fsgl.visibility): the scene's BVH, uploaded to ``ctx``."""
    check_triangle_count(ctx, len(geometry.mesh.faces))
    coverage = CoverageTables.for_context(ctx, geometry)
    records = coverage.triangle_records if coverage is not None else None
    return build_bvh(geometry.triangles, records).upload(ctx, coverage)


def check_triangle_count(ctx: moderngl.Context, count: int) -> None:
    """Refuse a scene whose BVH would not fit the driver's buffer textures, before spending
    the time and memory to build it: its triangle texture (3 texels a triangle; the nodes,
    fewer than one a triangle, take 2 each) must fit (llvmpipe: 44M triangles)."""
    limit = max_texels(ctx)
    if count * TEXELS_PER_TRIANGLE > limit:  # 3 count is never a power of two: it is not padded
        raise FsglError(f"the scene has {count} triangles; this OpenGL driver's buffer textures of {limit} texels "
                        f"hold the BVH of at most {limit // TEXELS_PER_TRIANGLE} triangles; use fewer triangles "
                        f"(or a GPU driver)")


def build_bvh(triangles: np.ndarray, coverage_records: np.ndarray | None = None) -> Bvh:
    """The BVH of ``triangles``, (F, 3, 3) world-space vertices (F may be 0);
    ``coverage_records``: (F,) each triangle's coverage record + 1, 0 where opaque
    (fsgl/visibility/bvh_alpha.py), stored in its word 1 .w."""
    tris = np.asarray(triangles, dtype=np.float32)
    if tris.ndim != 3 or tris.shape[1:] != (3, 3):
        raise ValueError(f"triangles must have shape (F, 3, 3), not {tris.shape}")
    if not np.isfinite(tris).all():
        raise ValueError("triangle vertices contain NaN or Inf")
    count = len(tris)
    if count > MAX_TRIANGLES:
        raise FsglError(f"the scene has {count} triangles; the BVH holds at most {MAX_TRIANGLES}")
    if count == 0:
        tris = np.zeros((1, 3, 3), np.float32)  # a degenerate dummy (see the module docstring)

    # Axis-wise min/max over the three vertices (np.minimum of slices: 10x faster than
    # .min(axis=1) on a length-3 axis).
    lo = np.minimum(np.minimum(tris[:, 0], tris[:, 1]), tris[:, 2])
    hi = np.maximum(np.maximum(tris[:, 0], tris[:, 1]), tris[:, 2])
    order, levels = split_levels(lo, hi, LEAF_SIZE, MAX_DEPTH)
    lo, hi = lo[order], hi[order]
    depth = len(levels) - 1
    assert depth <= MAX_DEPTH, f"BVH depth {depth} exceeds the traversal stack"
    refs, child_lo, child_hi = _child_slots(levels, lo, hi)
    packed = _pack_triangles(tris[order], order)
    if coverage_records is not None and count:
        packed[:, 1, 3] = coverage_records[order]
    grid = BoxGrid.spanning(lo.min(axis=0), hi.max(axis=0))
    return Bvh(_pack_nodes(refs, grid.below(child_lo), grid.above(child_hi)), packed, count, depth, grid)


# -- boxes and node order ----------------------------------------------------------------
def _child_slots(levels: list[Level], lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per interior node and child: packed reference and box (lower, upper corner)."""
    start = np.concatenate([level.child_start for level in levels])
    count = np.concatenate([level.child_count for level in levels])
    interior = count > LEAF_SIZE
    # Interior children are numbered level by level in the order they appear.
    refs = ~((start << LEAF_COUNT_BITS) | (count - 1))
    refs[interior] = np.arange(1, interior.sum() + 1)

    child_lo = np.zeros(start.shape + (3,), np.float32)
    child_hi = np.zeros_like(child_lo)
    # Leaves tile the sorted triangles (only a one-triangle scene repeats its leaf).
    leaf_start = start[~interior]
    rank = np.argsort(leaf_start)
    child_lo[~interior] = _scatter_back(np.minimum.reduceat(lo, leaf_start[rank], axis=0), rank)
    child_hi[~interior] = _scatter_back(np.maximum.reduceat(hi, leaf_start[rank], axis=0), rank)
    # Interior boxes bottom-up: a child's box is the union of its own two children's.
    for level in reversed(levels):
        rows = slice(level.first_id, level.first_id + len(level.child_start))
        inner = interior[rows]
        ids = refs[rows][inner]
        child_lo[rows][inner] = np.minimum(child_lo[ids, 0], child_lo[ids, 1])
        child_hi[rows][inner] = np.maximum(child_hi[ids, 0], child_hi[ids, 1])

    # Store the nodes depth first, the left child (32 bytes) right after its
    # parent: fewer cache misses than level order, a few percent on 1M triangles.
    position = _depth_first_positions(levels, refs, interior)
    order = np.argsort(position)
    refs[interior] = position[refs[interior]]
    return refs[order], child_lo[order], child_hi[order]


def _depth_first_positions(levels: list[Level], refs: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """Pre-order position of every interior node (numbered level by level) in the tree."""
    child = np.where(interior, refs, 0)  # leaves point at node 0 here, and are masked out
    size = np.ones(len(refs), np.int64)  # interior nodes in each subtree, itself included
    for level in reversed(levels):
        rows = slice(level.first_id, level.first_id + len(level.child_start))
        size[rows] += (size[child[rows]] * interior[rows]).sum(axis=1)
    position = np.zeros(len(refs), np.int64)
    for level in levels:
        rows = slice(level.first_id, level.first_id + len(level.child_start))
        inner = interior[rows]
        left_size = size[child[rows, 0]] * inner[:, 0]
        offset = np.stack([np.ones_like(left_size), 1 + left_size], axis=1)
        position[child[rows][inner]] = (position[rows, None] + offset)[inner]
    return position


def _scatter_back(values: np.ndarray, rank: np.ndarray) -> np.ndarray:
    out = np.empty_like(values)
    out[rank] = values
    return out


# -- packing ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class BoxGrid:
    """The grid of the nodes' 16-bit box planes: coordinate q (0 <= q < 2^16) of axis a
    stands for origin[a] + q * step[a], computed in float32 (module docstring)."""

    origin: np.ndarray  # (3,) float32
    step: np.ndarray    # (3,) float32, > 0

    @staticmethod
    def spanning(lo: np.ndarray, hi: np.ndarray) -> "BoxGrid":
        """The grid over the box [lo, hi] (float32 corners), from 2.5 steps below it: no
        corner rounded outward (below, above) leaves the 16 bits."""
        lo64, hi64 = lo.astype(np.float64), hi.astype(np.float64)
        magnitude = np.maximum(np.abs(lo64), np.abs(hi64)).astype(np.float32)
        # A step at least 8 float32 ulps of the coordinates: the float32 reconstruction
        # origin + q * step is then within a fraction of a step of its exact value.
        step = np.maximum((hi64 - lo64) / GRID_SPAN, np.maximum(8.0 * np.spacing(magnitude), GRID_MIN_STEP))
        step32 = step.astype(np.float32)
        origin32 = (lo64 - 2.5 * step32).astype(np.float32)
        if not (np.isfinite(origin32).all() and np.isfinite(step32).all()):
            raise FsglError("the scene's coordinates are too large for float32 bounding boxes")
        return BoxGrid(origin32, step32)

    def _steps(self, corner: np.ndarray) -> np.ndarray:
        return (corner.astype(np.float64) - self.origin.astype(np.float64)) / self.step.astype(np.float64)

    def below(self, corner: np.ndarray) -> np.ndarray:
        """(..., 3) uint32 grid coordinates a step under float32 corners of the grid's box."""
        return np.clip(np.floor(self._steps(corner)) - 1, 0, 0xFFFF).astype(np.uint32)

    def above(self, corner: np.ndarray) -> np.ndarray:
        """(..., 3) uint32 grid coordinates a step over float32 corners of the grid's box."""
        return np.clip(np.ceil(self._steps(corner)) + 1, 0, 0xFFFF).astype(np.uint32)

    def corners(self, q: np.ndarray) -> np.ndarray:
        """(..., 3) float32 corners at grid coordinates ``q``, as the shader computes them."""
        return self.origin + q.astype(np.float32) * self.step


def _pack_nodes(refs: np.ndarray, q_lo: np.ndarray, q_hi: np.ndarray) -> np.ndarray:
    """(I, 2, 4) uint32 texels: each child's 16-bit planes in pairs, and its reference."""
    planes = np.concatenate([q_lo, q_hi], axis=-1)  # (I, 2, 6)
    nodes = np.zeros((len(refs), 2, 4), np.uint32)
    nodes[..., :3] = planes[..., 0::2] | (planes[..., 1::2] << 16)
    nodes[..., 3] = refs.astype(np.int32).view(np.uint32)
    return nodes


def _pack_triangles(tris: np.ndarray, ids: np.ndarray) -> np.ndarray:
    out = np.zeros((len(tris), 3, 4), np.float32)
    v0 = tris[:, 0]
    edges = tris[:, 1:] - v0[:, None]
    edges[degenerate_triangles(tris)] = 0.0
    out[:, 0, :3] = v0
    out[:, 1:, :3] = edges
    out.view(np.int32)[:, 0, 3] = ids
    return out


def degenerate_triangles(triangles: np.ndarray) -> np.ndarray:
    """(F,) bool: the triangles that ``bvh_occluded`` and ``bvh_closest_hit`` never hit."""
    # float64: the squared lengths of float32 edges neither overflow nor underflow here.
    a = (triangles[:, 1] - triangles[:, 0]).astype(np.float64).T
    b = (triangles[:, 2] - triangles[:, 0]).astype(np.float64).T
    cross2 = ((a[1] * b[2] - a[2] * b[1]) ** 2 + (a[2] * b[0] - a[0] * b[2]) ** 2
              + (a[0] * b[1] - a[1] * b[0]) ** 2)
    return cross2 <= DEGENERATE_SINE ** 2 * (a * a).sum(axis=0) * (b * b).sum(axis=0)
