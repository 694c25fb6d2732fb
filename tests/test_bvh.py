"""The BVH (fsgl/visibility/bvh.py + glsl/visibility/bvh.glsl) against brute force.

A test kernel (tests/glsl/bvh_rays.comp) traces one ray per invocation through
``bvh_occluded`` and ``bvh_closest_hit``; numpy intersects the same float32 rays with every
triangle (Möller–Trumbore in float64). Hit or miss must agree exactly, except on rays that
float32 may decide either way: rays passing within a rounding-error margin of a triangle's
edge, grazing its plane, or hitting it at t ~ 0 or t ~ tmax. Those are left out of the
comparison, and counted so that they stay few.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable

import moderngl
import numpy as np
import pytest
import trimesh

from fsgl.errors import FsglError
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_FREE
from fsgl.resources import GLSL_DIR
from fsgl.visibility import bvh as bvh_module, bvh_build
from fsgl.gl.texel_textures import never_power_of_two
from fsgl.visibility.bvh import (BVH_STACK_SIZE, LEAF_COUNT_BITS, LEAF_SIZE, MAX_DEPTH, BoxGrid, Bvh, build_bvh,
                                 check_triangle_count, degenerate_triangles)
from conftest import KERNELS

RAY_BINDING, RESULT_BINDING = BINDING_FREE, BINDING_FREE + 1  # tests/glsl/bvh_rays.comp
RAYS = 3000


# -- scenes ---------------------------------------------------------------------------------
def soup(rng: np.random.Generator, count: int = 2000) -> np.ndarray:
    centres = rng.random((count, 1, 3))
    return (centres + (rng.random((count, 3, 3)) - 0.5) * 0.15).astype(np.float32)


def mesh_triangles(mesh: trimesh.Trimesh) -> np.ndarray:
    return mesh.vertices[mesh.faces].astype(np.float32)


def icosphere(rng: np.random.Generator) -> np.ndarray:
    return mesh_triangles(trimesh.creation.icosphere(subdivisions=3, radius=2.0))


def torus(rng: np.random.Generator) -> np.ndarray:
    return mesh_triangles(trimesh.creation.torus(major_radius=1.0, minor_radius=0.35))


def big_and_small(rng: np.random.Generator) -> np.ndarray:
    """A 200-unit ground quad, 600 tiny triangles (1e-3) in a 0.1 box, 600 medium ones."""
    ground = np.array([[[-100, 0, -100], [100, 0, -100], [100, 0, 100]],
                       [[-100, 0, -100], [100, 0, 100], [-100, 0, 100]]], np.float64)
    tiny = rng.random((600, 1, 3)) * 0.1 + [0.0, 0.5, 0.0] + (rng.random((600, 3, 3)) - 0.5) * 1e-3
    medium = (rng.random((600, 1, 3)) - 0.5) * [6, 2, 6] + [0, 1.2, 0] + (rng.random((600, 3, 3)) - 0.5) * 0.3
    return np.concatenate([ground, tiny, medium]).astype(np.float32)


def axis_aligned(rng: np.random.Generator) -> np.ndarray:
    """Boxes: every box of the tree is flat along some axis (a face's plane)."""
    boxes = [trimesh.creation.box(extents=rng.random(3) + 0.2).apply_translation(rng.random(3) * 4)
             for _ in range(30)]
    return mesh_triangles(trimesh.util.concatenate(boxes))


def skewed(rng: np.random.Generator) -> np.ndarray:
    """Clusters whose Morton codes are 1, 2, 4, ..., 2**62: an unclamped split peels off one
    cluster per level (depth ~ 63), so the depth bound has to kick in."""
    grid = 2 ** bvh_build.MORTON_BITS - 1
    centres = np.zeros((64, 3))
    for bit in range(63):  # code bit 3k + 2 - axis is bit k of the grid coordinate on axis
        axis, level = 2 - bit % 3, bit // 3
        centres[bit, axis] = 2.0 ** level
    centres = (centres + 0.5) / grid  # cell middles: float rounding cannot move a centre
    centres[63] = 1.0  # sets the bounds: the grid spans [0, 1]
    # Triangles whose boxes are centred on their cluster's centre, of sizes 0.05 to 0.3.
    # Their planes miss the centre, so that scaled copies are parallel, not coplanar.
    shapes = np.array([[[-1, -1, -1], [1, 1, -1], [1, -1, 1]], [[1, -1, -1], [-1, 1, -1], [-1, -1, 1]],
                       [[-1, 1, 1], [1, -1, 1], [1, 1, -1]]], np.float64)
    per_cluster = 3 * LEAF_SIZE
    size = rng.uniform(0.05, 0.3, size=(64, per_cluster, 1, 1))
    tris = centres[:, None, None] + size * shapes[np.arange(per_cluster) % 3]
    return tris.reshape(-1, 3, 3).astype(np.float32)


def identical(rng: np.random.Generator) -> np.ndarray:
    """One triangle, 100 times: all Morton codes are equal."""
    return np.repeat(soup(rng, 1), 100, axis=0)


def far_away(rng: np.random.Generator) -> np.ndarray:
    """A unit soup 5e4 from the origin: 8 float32 ulps there (0.03) are coarser than the
    grid's span would make its steps (fsgl/visibility/bvh.py BoxGrid)."""
    return (soup(rng, 500) + np.float32([3e4, -2e4, 5e4])).astype(np.float32)


SCENES: dict[str, Callable[[np.random.Generator], np.ndarray]] = {
    "soup": soup, "icosphere": icosphere, "torus": torus, "big_and_small": big_and_small,
    "axis_aligned": axis_aligned, "skewed": skewed, "identical": identical, "far_away": far_away,
}


# -- rays -----------------------------------------------------------------------------------
@dataclass
class Rays:
    origins: np.ndarray  # (N, 3) float32
    dirs: np.ndarray     # (N, 3) float32, not unit length
    tmax: np.ndarray     # (N,) float32


def random_rays(rng: np.random.Generator, triangles: np.ndarray, count: int = RAYS,
                axis_aligned: bool = False) -> Rays:
    """Random directions of random length (0.1 to 10), from anywhere in the scene's box
    (grown by 20%) for half the rays, from near a random triangle (like shadow rays, and
    so that small triangles are hit too) for the other half. Half the rays go to infinity
    (tmax = 1e30), half stop somewhere inside the scene."""
    lo, hi = triangles.reshape(-1, 3).min(0), triangles.reshape(-1, 3).max(0)
    size = hi - lo
    origins = lo - 0.1 * size + rng.random((count, 3)) * 1.2 * size
    local = np.arange(count) % 4 >= 2
    picked = triangles[rng.integers(len(triangles), size=local.sum())].astype(np.float64)
    u, v = rng.random((2, len(picked), 1))
    u, v = np.where(u + v > 1, 1 - u, u), np.where(u + v > 1, 1 - v, v)
    scale = np.linalg.norm(picked[:, 1] - picked[:, 0], axis=1, keepdims=True)
    origins[local] = (picked[:, 0] + u * (picked[:, 1] - picked[:, 0]) + v * (picked[:, 2] - picked[:, 0])
                      + rng.normal(size=(len(picked), 3)) * scale)
    dirs = rng.normal(size=(count, 3))
    if axis_aligned:  # zero components: a third along one axis, a third in a coordinate plane
        zero = rng.integers(0, 3, size=count)
        dirs[np.arange(count), zero] = 0.0
        along = np.arange(count) % 3 == 0
        dirs[along, (zero[along] + 1) % 3] = 0.0
    dirs *= (10.0 ** rng.uniform(-1, 1, size=(count, 1))) / np.linalg.norm(dirs, axis=1, keepdims=True)
    reach = np.linalg.norm(size) / np.linalg.norm(dirs, axis=1)
    tmax = np.where(np.arange(count) % 2 == 0, 1e30, rng.random(count) * reach)
    return Rays(origins.astype(np.float32), dirs.astype(np.float32), tmax.astype(np.float32))


# -- GPU ------------------------------------------------------------------------------------
@dataclass
class Hits:
    occluded: np.ndarray  # (N,) bool
    t: np.ndarray         # (N,) float: the nearest hit, negative for a miss
    triangle: np.ndarray  # (N,) int: its original index, -1 for a miss


@pytest.fixture(scope="module")
def kernel(gl_ctx: moderngl.Context) -> moderngl.ComputeShader:
    return ShaderLoader(gl_ctx).compute(str(KERNELS / "bvh_rays.comp"))


def trace_gpu(ctx: moderngl.Context, kernel: moderngl.ComputeShader | None, bvh: Bvh, rays: Rays) -> Hits:
    """Trace ``rays`` through ``bvh`` with ``kernel`` (None: the plain bvh_rays.comp)."""
    packed = np.zeros((len(rays.tmax), 2, 4), np.float32)
    packed[:, 0, :3], packed[:, 0, 3], packed[:, 1, :3] = rays.origins, rays.tmax, rays.dirs
    buffers = bvh.upload(ctx)
    ray_buffer = ctx.buffer(packed.tobytes())
    results = ctx.buffer(reserve=len(packed) * 16)
    try:
        if kernel is None:
            kernel = ShaderLoader(ctx).compute(str(KERNELS / "bvh_rays.comp"), buffers.defines)
        buffers.bind(kernel)
        ray_buffer.bind_to_storage_buffer(RAY_BINDING)
        results.bind_to_storage_buffer(RESULT_BINDING)
        kernel["ray_count"] = len(packed)
        kernel.run((len(packed) + 63) // 64)
        out = np.frombuffer(results.read(), np.float32).reshape(-1, 4)
    finally:
        for resource in (buffers, ray_buffer, results):
            resource.release()
    return Hits(out[:, 0] > 0.5, out[:, 1].astype(np.float64), out[:, 2].astype(np.int64))


# -- numpy reference ------------------------------------------------------------------------
@dataclass
class Reference:
    t: np.ndarray          # (N,) nearest hit t in (0, tmax), inf for a miss
    t_error: np.ndarray    # (N,) float32's absolute rounding error in that t (roughly)
    triangle: np.ndarray   # (N,) its index, -1 for a miss
    ambiguous: np.ndarray  # (N,) float32 may decide some triangle either way


def trace_numpy(triangles: np.ndarray, rays: Rays, chunk: int = 128) -> Reference:
    """Möller–Trumbore in float64 of every ray against every triangle."""
    tris = triangles.astype(np.float64)
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    valid = ~degenerate_triangles(triangles)
    area = np.linalg.norm(np.cross(e1, e2), axis=1)
    count = len(rays.tmax)
    best_t, best_j, t_error = np.full(count, np.inf), np.full(count, -1), np.zeros(count)
    ambiguous = np.zeros(count, bool)
    for start in range(0, count, chunk):
        rows = slice(start, start + chunk)
        o = rays.origins[rows, None].astype(np.float64)
        d = rays.dirs[rows, None].astype(np.float64)
        tmax = rays.tmax[rows, None].astype(np.float64)
        p = np.cross(d, e2)
        det = (e1 * p).sum(-1)
        s = o - v0
        q = np.cross(s, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v, t = (s * p).sum(-1) / det, (d * q).sum(-1) / det, (e2 * q).sum(-1) / det
            # float32 rounding of u and v grows with |s| |p| / |det| (far or grazing rays).
            tol = 1e-5 * (1.0 + (np.linalg.norm(s, axis=-1) * np.linalg.norm(p, axis=-1)
                                 + np.linalg.norm(d, axis=-1) * np.linalg.norm(q, axis=-1)) / np.abs(det))
            edge = np.minimum(np.minimum(u, v), 1.0 - u - v)
            grazing = np.abs(det) < 1e-3 * area * np.linalg.norm(d, axis=-1)
        usable = valid & (det != 0.0)
        hit = usable & (edge >= 0.0) & (t > 0.0) & (t < tmax)
        # t is a difference of terms of size |s| / |d| (float32 origin minus vertex).
        t_tol = 1e-5 * (np.linalg.norm(s, axis=-1) / np.linalg.norm(d, axis=-1) + np.abs(t))
        near = valid & (edge > -tol) & (t > -t_tol) & (t < tmax + t_tol)
        close = grazing | (np.abs(edge) < tol) | (np.abs(t) < t_tol) | (np.abs(t - tmax) < t_tol)
        ambiguous[rows] = (near & close).any(axis=1)
        t_hit = np.where(hit, t, np.inf)
        best_j[rows] = np.where(hit.any(axis=1), t_hit.argmin(axis=1), -1)
        best_t[rows] = t_hit.min(axis=1)
        t_error[rows] = np.take_along_axis(t_tol, np.maximum(best_j[rows], 0)[:, None], axis=1)[:, 0]
        # Two hits at almost the same distance: either may be reported as the nearest.
        second = np.partition(t_hit, 1, axis=1)[:, 1] if t_hit.shape[1] > 1 else np.full(len(o), np.inf)
        ambiguous[rows] |= np.isfinite(second) & (second < best_t[rows] * (1 + 1e-4))
    return Reference(best_t, t_error, best_j, ambiguous)


def assert_agree(hits: Hits, ref: Reference, max_ambiguous: float = 0.03) -> None:
    keep = ~ref.ambiguous
    assert keep.mean() >= 1 - max_ambiguous, f"{ref.ambiguous.sum()} rays were ambiguous"
    hit = np.isfinite(ref.t)
    assert 0.05 < hit[keep].mean() < 0.95, "the rays should both hit and miss"
    np.testing.assert_array_equal(hits.occluded[keep], hit[keep], "bvh_occluded")
    np.testing.assert_array_equal(hits.t[keep] >= 0, hit[keep], "bvh_closest_hit: hit or miss")
    both = keep & hit
    error = np.abs(hits.t[both] - ref.t[both])
    assert (error <= 1e-4 * ref.t[both] + ref.t_error[both]).all(), f"bvh_closest_hit: t off by {error.max()}"
    np.testing.assert_array_equal(hits.triangle[both], ref.triangle[both], "closest triangle")
    assert (hits.triangle[keep & ~hit] == -1).all()


# -- tree invariants ------------------------------------------------------------------------
def check_invariants(bvh: Bvh, triangles: np.ndarray) -> None:
    refs = bvh.refs.astype(np.int64)
    lo, hi = bvh.child_boxes
    assert np.isfinite(lo).all() and np.isfinite(hi).all() and np.isfinite(bvh.triangles[..., :3]).all()  # w: int bits
    assert (lo <= hi).all()
    interior = refs >= 0
    # A tree: every node but the root is the child of exactly one node.
    assert np.array_equal(np.sort(refs[interior]), np.arange(1, bvh.node_count))
    # Depth first: a left interior child comes right after its parent.
    parents = np.arange(bvh.node_count)
    assert (refs[interior[:, 0], 0] == parents[interior[:, 0]] + 1).all()

    # Every triangle in exactly one leaf; the leaves tile the stored triangles.
    code = ~refs[~interior]
    first, count = code >> LEAF_COUNT_BITS, (code & ((1 << LEAF_COUNT_BITS) - 1)) + 1
    assert (count <= LEAF_SIZE).all()
    stored = np.sort(np.concatenate([np.arange(f, f + c) for f, c in zip(first, count)]))
    if len(triangles) > 1:
        np.testing.assert_array_equal(stored, np.arange(len(triangles)))
    ids = bvh.triangle_ids
    np.testing.assert_array_equal(np.sort(ids), np.arange(max(1, len(triangles))))
    if len(triangles):
        np.testing.assert_array_equal(bvh.triangles[:, 0, :3], triangles[ids, 0])

    # Leaf boxes hold their triangles' bounds, and are at most 2 grid steps (the rounding
    # outward, fsgl/visibility/bvh.py) wider a side; interior child boxes exactly the union
    # of that child's own two boxes (so each child lies inside its parent).
    step = bvh.grid.step
    for (row, slot), f, c in zip(np.argwhere(~interior), first, count):
        corners = triangles[ids[f:f + c]].reshape(-1, 3) if len(triangles) else np.zeros((1, 3))
        assert (lo[row, slot] < corners.min(0)).all() and (hi[row, slot] > corners.max(0)).all()
        assert (lo[row, slot] >= corners.min(0) - 2.01 * step).all()
        assert (hi[row, slot] <= corners.max(0) + 2.01 * step).all()
    child = refs[interior]
    np.testing.assert_array_equal(lo[interior], lo[child].min(axis=1))
    np.testing.assert_array_equal(hi[interior], hi[child].max(axis=1))

    # Depth, level by level from the root.
    depth, level = 0, np.array([0])
    while True:
        below = refs[level][interior[level]]
        if not len(below):
            break
        depth, level = depth + 1, below
    assert depth == bvh.depth <= MAX_DEPTH < BVH_STACK_SIZE


# -- tests ----------------------------------------------------------------------------------
def test_glsl_constants_match_python() -> None:
    text = (GLSL_DIR / "visibility" / "bvh.glsl").read_text()
    defines = dict(re.findall(r"^#define (BVH_\w+) (\d+)$", text, flags=re.MULTILINE))
    assert defines == {"BVH_STACK_SIZE": str(BVH_STACK_SIZE), "BVH_LEAF_COUNT_BITS": str(LEAF_COUNT_BITS)}


@pytest.mark.parametrize("offset", [0.0, 1.0, -7e3, 3e6])
def test_the_box_grid_rounds_outward_in_float32(offset: float, rng: np.random.Generator) -> None:
    # Boxes of any size in a scene box, as the shader rebuilds them (origin + q * step in
    # float32): never inside the true corner, at most 2 steps (and a rounding) outside it.
    lo, hi = np.float32([offset - 5, offset, offset]), np.float32([offset + 5, offset + 1e-3, offset])
    grid = BoxGrid.spanning(lo, hi)
    assert (grid.step > 0).all()
    corners = (lo + rng.random((10000, 3)) * (hi - lo)).astype(np.float32)
    corners[:4] = [lo, hi, lo, hi]
    below, above = grid.corners(grid.below(corners)), grid.corners(grid.above(corners))
    assert (below <= corners).all() and (above >= corners).all()
    assert (below >= corners - 2.5 * grid.step).all() and (above <= corners + 2.5 * grid.step).all()
    assert grid.above(hi).max() < 0xFFFF and grid.below(lo).min() > 0  # neither was clipped


@pytest.mark.parametrize("scene", SCENES)
def test_tree_invariants(scene: str, rng: np.random.Generator) -> None:
    triangles = SCENES[scene](rng)
    check_invariants(build_bvh(triangles), triangles)


def test_depth_bound_is_enforced_on_morton_splits(rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bvh_build, "MAX_CLUSTERS", 1)  # no cluster tree: Morton splits from the root
    triangles = skewed(rng)
    assert build_bvh(triangles).depth <= MAX_DEPTH
    monkeypatch.setattr(bvh_module, "MAX_DEPTH", 100)  # without the bound the tree is deeper
    assert build_bvh(triangles).depth > MAX_DEPTH


def test_a_tight_depth_bound_overrides_the_cluster_tree(rng: np.random.Generator,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    # The SAH puts the ground quad in a leaf near the root and its 1,200 small triangles
    # deeper than balanced splits would; 4 * 2**9 = 2,048 leaves' worth of room at depth 8
    # leaves the tree almost no slack, so both phases' splits must give way to the bound.
    triangles = big_and_small(rng)
    assert build_bvh(triangles).depth > 8
    monkeypatch.setattr(bvh_module, "MAX_DEPTH", 8)
    bvh = build_bvh(triangles)
    assert bvh.depth <= 8
    check_invariants(bvh, triangles)


def test_the_cluster_tree_isolates_large_triangles(rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch) -> None:
    # A ground quad beside small triangles: Morton splits alone put the quad in leaves with
    # small triangles, whose boxes then span the ground (the default scene's case).
    triangles = big_and_small(rng)
    hlbvh = build_bvh(triangles).sah_cost()
    monkeypatch.setattr(bvh_build, "MAX_CLUSTERS", 1)
    assert hlbvh < 0.5 * build_bvh(triangles).sah_cost()


@pytest.mark.parametrize("scene", ["soup", "icosphere", "torus", "big_and_small", "axis_aligned", "skewed"])
def test_rays_match_brute_force(scene: str, gl_ctx: moderngl.Context, kernel: moderngl.ComputeShader,
                                rng: np.random.Generator) -> None:
    triangles = SCENES[scene](rng)
    rays = random_rays(rng, triangles, axis_aligned=scene == "axis_aligned")
    assert_agree(trace_gpu(gl_ctx, kernel, build_bvh(triangles), rays), trace_numpy(triangles, rays))


@pytest.fixture(scope="module")
def slab_kernel(gl_ctx: moderngl.Context) -> moderngl.ComputeShader:
    return ShaderLoader(gl_ctx).compute(str(KERNELS / "bvh_slabs.comp"))


@pytest.mark.parametrize("distance", [0.0, 1e-3, 1.0, 1e2, 1e4])
@pytest.mark.parametrize("scene_box", [(-1.0, 1.0), (1000.0, 1000.5)])
def test_a_box_test_never_misses_a_box_that_the_ray_touches(distance: float, scene_box: tuple[float, float],
                                                             gl_ctx: moderngl.Context, slab_kernel: moderngl.ComputeShader,
                                                             rng: np.random.Generator) -> None:
    """The shader's slab distances (bvh_slabs, one multiply-add a plane) against the exact
    ones in float64: every float32 ray that touches a child's true box (its grid planes a
    step inside, fsgl/visibility/bvh.py) is reported as entering it, from origins on the box
    up to ``distance`` scene sizes away, grazing faces and corners, along axes too."""
    count = 4000
    grid = BoxGrid.spanning(np.full(3, scene_box[0], np.float32), np.full(3, scene_box[1], np.float32))
    q_lo = rng.integers(0, 65000, size=(count, 3))
    q_hi = np.minimum(q_lo + rng.integers(2, 3000, size=(count, 3)) ** rng.integers(1, 3, size=(count, 1)), 65535)
    origin64, step64 = grid.origin.astype(np.float64), grid.step.astype(np.float64)
    lo, hi = origin64 + (q_lo + 1) * step64, origin64 + (q_hi - 1) * step64  # the true box
    # A point of the true box's surface: one axis pinned to a face, the rest anywhere on it
    # (a fifth of the points at a corner).
    target = lo + rng.random((count, 3)) * (hi - lo)
    face = rng.integers(0, 3, count)
    target[np.arange(count), face] = np.where(rng.random((count, 1)) < 0.5, lo, hi)[np.arange(count), face]
    corner = rng.random(count) < 0.2
    target[corner] = np.where(rng.random((corner.sum(), 3)) < 0.5, lo[corner], hi[corner])
    dirs = rng.normal(size=(count, 3))
    dirs[rng.random((count, 3)) < 0.1] = 0.0  # along axes and planes too
    dirs[~dirs.any(axis=1), 0] = 1.0
    dirs = (dirs / np.linalg.norm(dirs, axis=1, keepdims=True)).astype(np.float32)
    size = (scene_box[1] - scene_box[0]) * math.sqrt(3)
    origins = (target - dirs * distance * size).astype(np.float32)
    tmax = np.where(np.arange(count) % 2 == 0, 1e30, 2.0 * (distance + 1.0) * size).astype(np.float32)
    packed = np.zeros((count, 4, 4), np.float32)
    packed[:, 0, :3], packed[:, 0, 3], packed[:, 1, :3] = origins, tmax, dirs
    packed[:, 2, :3], packed[:, 3, :3] = q_lo, q_hi
    kernel = slab_kernel
    rays, entries = gl_ctx.buffer(packed.tobytes()), gl_ctx.buffer(reserve=4 * count)
    try:
        kernel["bvh_grid_origin"], kernel["bvh_grid_step"] = tuple(map(float, grid.origin)), tuple(map(float, grid.step))
        kernel["ray_count"] = count
        rays.bind_to_storage_buffer(RAY_BINDING)
        entries.bind_to_storage_buffer(RESULT_BINDING)
        kernel.run(-(-count // 64))
        entry = np.frombuffer(entries.read(), np.float32)
    finally:
        rays.release()
        entries.release()
    # The exact slab test of the float32 rays against the true boxes.
    o, d = origins.astype(np.float64), dirs.astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - o) / d, (hi - o) / d
    along = d == 0  # an axis the ray does not move along: inside its slab or never
    inside = (lo <= o) & (o <= hi)
    t_near = np.where(along, np.where(inside, -np.inf, np.inf), np.minimum(t0, t1)).max(axis=1)
    t_far = np.where(along, np.where(inside, np.inf, -np.inf), np.maximum(t0, t1)).min(axis=1)
    touches = (t_near <= t_far) & (t_far >= 0) & (np.maximum(t_near, 0) <= tmax)
    assert touches.mean() > 0.5
    missed = touches & (entry < 0)
    assert not missed.any(), f"{missed.sum()} of {touches.sum()} rays that touch their box missed it"


def test_empty_scene(gl_ctx: moderngl.Context, kernel: moderngl.ComputeShader, rng: np.random.Generator) -> None:
    bvh = build_bvh(np.zeros((0, 3, 3), np.float32))
    assert bvh.is_empty and bvh.node_count == 1 and len(bvh.triangles) == 1
    check_invariants(bvh, np.zeros((0, 3, 3), np.float32))
    rays = random_rays(rng, np.array([[[-1, -1, -1], [1, 1, 1], [0, 0, 0]]], np.float32), 256)
    rays.origins[:8] = 0.0  # through the dummy triangle's position
    hits = trace_gpu(gl_ctx, kernel, bvh, rays)
    assert not hits.occluded.any() and (hits.t < 0).all() and (hits.triangle == -1).all()


def test_single_triangle(gl_ctx: moderngl.Context, kernel: moderngl.ComputeShader) -> None:
    triangle = np.array([[[-1, -1, 5], [1, -1, 5], [0, 1, 5]]], np.float32)
    bvh = build_bvh(triangle)
    check_invariants(bvh, triangle)
    rays = Rays(np.zeros((2, 3), np.float32), np.array([[0, 0, 1], [0, 0, -1]], np.float32),
                np.full(2, 1e30, np.float32))
    hits = trace_gpu(gl_ctx, kernel, bvh, rays)
    assert hits.occluded.tolist() == [True, False]
    assert hits.triangle.tolist() == [0, -1]


def test_tmax_and_direction_length(gl_ctx: moderngl.Context, kernel: moderngl.ComputeShader,
                                   rng: np.random.Generator) -> None:
    """A wall at distance 5 behind a few distant triangles; t is in units of |dir|."""
    wall = np.array([[[-10, -10, 5], [10, -10, 5], [0, 10, 5]]], np.float32)
    triangles = np.concatenate([wall, soup(rng, 50) + np.float32(20.0)])
    rays = Rays(np.zeros((5, 3), np.float32),
                np.array([[0, 0, 1], [0, 0, 1], [0, 0, 2], [0, 0, 2], [0, 0, 0]], np.float32),
                np.array([4.0, 6.0, 2.4, 2.6, 1e30], np.float32))
    hits = trace_gpu(gl_ctx, kernel, build_bvh(triangles), rays)
    assert hits.occluded.tolist() == [False, True, False, True, False]
    np.testing.assert_allclose(hits.t, [-1.0, 5.0, -1.0, 2.5, -1.0], rtol=1e-6)
    assert hits.triangle.tolist() == [-1, 0, -1, 0, -1]


def test_degenerate_triangles_are_never_hit(gl_ctx: moderngl.Context, kernel: moderngl.ComputeShader,
                                            rng: np.random.Generator) -> None:
    point = np.array([[0.5, 0.5, 0.5]] * 3)
    repeated = np.array([[0.2, 0.2, 0.2], [0.2, 0.2, 0.2], [0.9, 0.1, 0.4]])
    collinear = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.25, 0.25, 0.25]])
    flat = np.array([[0.0, 0.7, 0.0], [1.0, 0.7, 0.0], [0.3, 0.7, 0.0]])  # collinear along x
    degenerate = np.stack([point, repeated, collinear, flat]).astype(np.float32)
    triangles = np.concatenate([degenerate, soup(rng, 200)])
    assert degenerate_triangles(triangles).tolist() == [True] * 4 + [False] * 200
    bvh = build_bvh(triangles)
    check_invariants(bvh, triangles)
    # Rays straight at the degenerate triangles' points and segments, from all around.
    targets = np.concatenate([degenerate.reshape(-1, 3), (degenerate[:, 0] + degenerate[:, 1]) / 2])
    targets = np.repeat(targets, 40, axis=0)
    dirs = rng.normal(size=targets.shape)
    rays = Rays((targets - dirs).astype(np.float32), dirs.astype(np.float32),
                np.full(len(targets), 1e30, np.float32))
    hits = trace_gpu(gl_ctx, kernel, bvh, rays)
    assert not np.isin(hits.triangle, np.arange(4)).any()
    # The regular triangles are hit as usual; a scene of degenerate ones hides nothing.
    others = random_rays(rng, triangles)
    assert_agree(trace_gpu(gl_ctx, kernel, bvh, others), trace_numpy(triangles, others))
    hits = trace_gpu(gl_ctx, kernel, build_bvh(degenerate), rays)
    assert not hits.occluded.any() and (hits.triangle == -1).all()


def test_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="shape"):
        build_bvh(np.zeros((4, 3), np.float32))
    with pytest.raises(ValueError, match="NaN"):
        build_bvh(np.full((1, 3, 3), np.nan, np.float32))


# -- textures -------------------------------------------------------------------------------
def test_the_arrays_are_the_textures_texels(gl_ctx: moderngl.Context, rng: np.random.Generator) -> None:
    # 2000 triangles: 6000 texels (an item's texels one after another); the count padded
    # past a power of two (fsgl/gl/texel_textures.py), as the nodes' 2 texels each may need.
    bvh = build_bvh(soup(rng))
    textures = bvh.upload(gl_ctx)
    try:
        for texture, array in ((textures.nodes, bvh.nodes), (textures.triangles, bvh.triangles)):
            texels = array.reshape(-1, 4)
            assert texture.texels == never_power_of_two(len(texels))
            stored = np.frombuffer(texture.buffer.read(), np.float32).reshape(-1, 4)
            assert stored[:len(texels)].tobytes() == texels.tobytes()
    finally:
        textures.release()


def test_a_bvh_beyond_the_drivers_textures_is_refused(gl_ctx: moderngl.Context, rng: np.random.Generator,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    # 5000 triangles: 15000 texels; their nodes (fewer than 5000), 2 texels each, fewer.
    bvh = build_bvh(soup(rng, 5000))
    assert 2 * bvh.node_count < 14999
    monkeypatch.setattr(bvh_module, "TEXELS_CAP", 14999)
    with pytest.raises(FsglError, match=r"^the scene's BVH triangles needs 15000 texels; this OpenGL driver's "
                                        r"buffer textures hold at most 14999 \(GL_MAX_TEXTURE_BUFFER_SIZE\)$"):
        bvh.upload(gl_ctx)
    monkeypatch.setattr(bvh_module, "TEXELS_CAP", 15000)
    bvh.upload(gl_ctx).release()
    check_triangle_count(gl_ctx, 5000)
    with pytest.raises(FsglError, match=r"^the scene has 5001 triangles; this OpenGL driver's buffer textures of "
                                        r"15000 texels hold the BVH of at most 5000 triangles; use fewer triangles"):
        check_triangle_count(gl_ctx, 5001)
    monkeypatch.setattr(bvh_module, "TEXELS_CAP", 1 << 12)  # a power of two, as llvmpipe's 2^27
    check_triangle_count(gl_ctx, 1365)
    with pytest.raises(FsglError, match=r"at most 1365 triangles"):
        check_triangle_count(gl_ctx, 1366)


def test_the_cluster_tree_visits_fewer_nodes_on_shadow_rays(gl_ctx: moderngl.Context, rng: np.random.Generator,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    # The traversal's own counts (BVH_COUNT_VISITS, as tools/bench_bvh.py reads them) of
    # upward rays from the ground of big_and_small: what the SAH cost predicts, on real rays.
    triangles = big_and_small(rng)
    count = 1024
    origins = np.column_stack([rng.uniform(-90, 90, count), np.full(count, 1e-3), rng.uniform(-90, 90, count)])
    dirs = rng.normal(size=(count, 3))
    dirs[:, 1] = np.abs(dirs[:, 1])
    rays = Rays(origins.astype(np.float32), dirs.astype(np.float32), np.full(count, 1e30, np.float32))
    counting = ShaderLoader(gl_ctx).compute(str(KERNELS / "bvh_rays.comp"), {"CLOSEST_HIT": 0, "BVH_COUNT_VISITS": 1})
    visits = {}
    for clusters in (1, bvh_build.MAX_CLUSTERS):
        monkeypatch.setattr(bvh_build, "MAX_CLUSTERS", clusters)
        hits = trace_gpu(gl_ctx, counting, build_bvh(triangles), rays)
        nodes, tested = hits.t, hits.triangle  # the counting kernel's (nodes, triangles) slots
        assert (nodes >= 1).all() and (tested >= 0).all()
        visits[clusters] = nodes.mean() + tested.mean()
    assert visits[bvh_build.MAX_CLUSTERS] < 0.5 * visits[1], visits
