"""The BVH's topology, built on the CPU with numpy (fsgl/visibility/bvh.py packs and uploads it).

HLBVH (Pantaleoni & Luebke 2010; Garanzha et al. 2011, "Simpler and faster HLBVH"): the
triangles are sorted once by the Morton codes of their box centres (21 bits per axis); the
sorted runs that share a code prefix are *clusters* (octree cells, at most ``MAX_CLUSTERS``
of them); a binned surface-area-heuristic (SAH) tree over the clusters makes the top
levels, and inside each cluster a node's range is cut where the highest bit in which its
codes differ flips (a linear BVH, Karras 2012), in the middle if all its codes are equal.

Why both: Morton splits alone are cheap and near-optimal for triangles of similar size, but
a scene of a few large triangles beside many small ones (a ground quad under objects) puts
the large ones in leaves with small ones, whose boxes then cover the ground, and nearly
every shadow ray walks down to them. The SAH over clusters isolates them at the top: on the
default scene the tree's SAH cost halves, shadow rays are twice as fast and renders take
19-32% less time; on even meshes both trees are alike, and so are the build times
(docs/guide/benchmarks.md, "The BVH").

Both phases work level by level, every node of a depth at once: Python loops over depths
only. Depth bound: a child at depth ``d + 1`` may hold at most ``leaf_size * 2**(max_depth
- d)`` triangles (splits that would exceed it are replaced by the middle), which balanced
splits can always honour below it; so no interior node is deeper than ``max_depth``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MORTON_BITS = 21     # per axis: 63-bit codes in a uint64
MAX_CLUSTERS = 1024  # of the SAH phase (256 to 4096 render the default scene equally fast)
SAH_BINS = 16        # split candidates per axis and node (Wald 2007: 16 are as good as all)
# Kinds of a node that is being split (besides a cluster-tree node id >= 0):
MORTON = -1          # a range inside one cluster: the Morton split
MIDDLE = -2          # a range whose cluster split broke the depth bound: the middle


@dataclass(frozen=True)
class Level:
    """The interior nodes of one depth: their ranges of the stored triangles, and children."""

    first_id: int            # the level's nodes are interior nodes first_id, first_id + 1, ...
    child_start: np.ndarray  # (n, 2) int64 first stored triangle of each child
    child_count: np.ndarray  # (n, 2) int64 triangles in each child


def split_levels(lo: np.ndarray, hi: np.ndarray, leaf_size: int, max_depth: int) -> tuple[np.ndarray, list[Level]]:
    """The tree over triangles with boxes ``lo``, ``hi`` (F, 3): the stored order of the
    triangles (original indices) and the interior nodes, depth by depth, as ranges of it.
    Ranges of at most ``leaf_size`` triangles are leaves."""
    count = len(lo)
    codes = morton_codes(0.5 * (lo + hi))
    sorted_order = np.argsort(codes)  # ties (equal codes) are split at the middle, order irrelevant
    codes = codes[sorted_order]
    clusters = Clusters.of(codes, lo[sorted_order], hi[sorted_order])
    tree = ClusterTree.build(clusters, leaf_size, max_depth)
    # The stored order: the clusters in the cluster tree's order, each still sorted by code.
    sizes = clusters.sizes[tree.order]
    first = np.concatenate([[0], np.cumsum(sizes)])  # stored position of each cluster, and the end
    to_sorted = np.repeat(clusters.starts[tree.order] - first[:-1], sizes)  # sorted - stored position
    order = sorted_order[np.arange(count) + to_sorted]
    node_first = first[tree.first]
    node_left = first[tree.first + tree.left] - node_first
    node_count = first[tree.first + tree.count] - node_first

    starts = np.zeros(1, np.int64)
    counts = np.array([count], np.int64)
    kinds = np.array([0 if len(tree.first) else MORTON], np.int64)
    levels: list[Level] = []
    first_id = 0
    while len(starts):
        depth = len(levels)
        cap = child_cap(leaf_size, max_depth, depth)
        min_left, max_left = np.maximum(1, counts - cap), np.minimum(counts - 1, cap)
        if count == 1:  # the root must have two children: both are the one triangle
            child_start, child_count = np.zeros((1, 2), np.int64), np.ones((1, 2), np.int64)
            child_kinds = np.full((1, 2), MORTON)
        else:
            left = counts // 2
            child_kinds = np.full((len(starts), 2), MIDDLE)
            in_tree = kinds >= 0
            node = kinds[in_tree]
            assert (node_count[node] == counts[in_tree]).all()
            tree_left = node_left[node]
            kept = (tree_left >= min_left[in_tree]) & (tree_left <= max_left[in_tree])
            rows = np.flatnonzero(in_tree)[kept]
            left[rows] = tree_left[kept]
            child_kinds[rows] = tree.children[node[kept]]
            morton = np.flatnonzero(kinds == MORTON)
            first_sorted = starts[morton] + to_sorted[starts[morton]]
            left[morton] = np.clip(_morton_split(codes, first_sorted, counts[morton]),
                                   min_left[morton], max_left[morton])
            child_kinds[morton] = MORTON
            child_start = np.stack([starts, starts + left], axis=1)
            child_count = np.stack([left, counts - left], axis=1)
        levels.append(Level(first_id, child_start, child_count))
        first_id += len(starts)
        interior = child_count.ravel() > leaf_size
        starts, counts = child_start.ravel()[interior], child_count.ravel()[interior]
        kinds = child_kinds.ravel()[interior]
    return order, levels


def child_cap(leaf_size: int, max_depth: int, depth: int) -> int:
    """The most triangles a child of a node at ``depth`` may hold: the largest that balanced
    splits can still finish within the depth bound (both phases obey it)."""
    return leaf_size * 2 ** min(max_depth - depth, 62 - leaf_size.bit_length())


# -- clusters: runs of the sorted triangles that share a Morton code prefix -----------------
@dataclass(frozen=True)
class Clusters:
    starts: np.ndarray  # (C,) first sorted triangle of each cluster
    sizes: np.ndarray   # (C,) its triangles
    lo: np.ndarray      # (C, 3) its box
    hi: np.ndarray

    @staticmethod
    def of(codes: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> "Clusters":
        """The finest prefix clusters of sorted ``codes`` that are at most MAX_CLUSTERS."""
        def run_starts(bits: int) -> np.ndarray:
            prefix = codes >> np.uint64(3 * MORTON_BITS - bits)
            return np.flatnonzero(np.concatenate([[True], prefix[1:] != prefix[:-1]]))
        low, high = 0, 3 * MORTON_BITS  # the longest prefix with few enough runs, by bisection
        while low < high:
            bits = (low + high + 1) // 2
            low, high = (bits, high) if len(run_starts(bits)) <= MAX_CLUSTERS else (low, bits - 1)
        starts = run_starts(low)
        return Clusters(starts, np.diff(np.append(starts, len(codes))),
                        np.minimum.reduceat(lo, starts, axis=0), np.maximum.reduceat(hi, starts, axis=0))


@dataclass(frozen=True)
class ClusterTree:
    """A binned-SAH tree over the clusters. Node k (0: the root) holds the clusters
    ``order[first[k]:first[k] + count[k]]``, the first ``left[k]`` of them in its left child;
    ``children[k]`` are its children's node ids, or MORTON for a child of one cluster. A scene
    of one cluster has no nodes."""

    order: np.ndarray     # (C,) cluster indices in tree order
    first: np.ndarray     # (K,) int64
    count: np.ndarray     # (K,)
    left: np.ndarray      # (K,)
    children: np.ndarray  # (K, 2)

    @staticmethod
    def build(clusters: Clusters, leaf_size: int, max_depth: int) -> "ClusterTree":
        order = np.arange(len(clusters.sizes))
        weight = clusters.sizes.astype(np.float64)
        centre = 0.5 * (clusters.lo + clusters.hi).astype(np.float64)
        nodes: list[tuple[np.ndarray, ...]] = []  # per depth: first, count, left
        starts = np.zeros(1 if len(order) > 1 else 0, np.int64)
        counts = np.full(len(starts), len(order), np.int64)
        next_id = 1
        while len(starts):
            depth = len(nodes)
            cap = child_cap(leaf_size, max_depth, depth)
            left = _sah_partition(order, starts, counts, clusters, weight, centre, cap)
            nodes.append((starts, counts, left))
            child_start = np.stack([starts, starts + left], axis=1).ravel()
            child_count = np.stack([left, counts - left], axis=1).ravel()
            split = child_count > 1
            ids = np.full(len(child_count), MORTON, np.int64)
            ids[split] = next_id + np.arange(split.sum())
            next_id += int(split.sum())
            nodes[-1] += (ids.reshape(-1, 2),)
            starts, counts = child_start[split], child_count[split]
        if not nodes:
            empty = np.zeros(0, np.int64)
            return ClusterTree(order, empty, empty, empty, np.zeros((0, 2), np.int64))
        first, count, left, children = (np.concatenate(parts) for parts in zip(*nodes))
        return ClusterTree(order, first, count, left, children)


def _sah_partition(order: np.ndarray, starts: np.ndarray, counts: np.ndarray, clusters: Clusters,
                   weight: np.ndarray, centre: np.ndarray, cap: int) -> np.ndarray:
    """Split each range ``order[start:start + count]`` (of >= 2 clusters) by the binned SAH
    (triangle counts as weights), children at most ``cap`` triangles where a candidate
    allows; reorder it in place, left child first (stable); the left child's cluster counts."""
    n = len(starts)
    offsets = np.cumsum(counts) - counts  # each range's start in the gathered arrays
    node = np.repeat(np.arange(n), counts)
    position = np.arange(int(counts.sum())) + np.repeat(starts - offsets, counts)
    ids = order[position]
    c, w, lo, hi = centre[ids], weight[ids], clusters.lo[ids], clusters.hi[ids]
    total = np.add.reduceat(w, offsets)
    c_lo, c_hi = np.minimum.reduceat(c, offsets, axis=0), np.maximum.reduceat(c, offsets, axis=0)
    extent = c_hi - c_lo
    scale = np.where(extent > 0, SAH_BINS / np.where(extent > 0, extent, 1.0), 0.0)
    best_cost, best_axis, best_bin = np.full(n, np.inf), np.zeros(n, np.int64), np.zeros(n, np.int64)
    bins = np.minimum(((c - c_lo[node]) * scale[node]).astype(np.int64), SAH_BINS - 1)  # (m, 3)
    for axis in range(3):
        key = node * SAH_BINS + bins[:, axis]
        bin_weight = np.bincount(key, w, minlength=n * SAH_BINS).reshape(n, SAH_BINS)
        bin_lo = np.full((n * SAH_BINS, 3), np.inf, np.float32)
        bin_hi = np.full((n * SAH_BINS, 3), -np.inf, np.float32)
        for k in range(3):
            np.minimum.at(bin_lo[:, k], key, lo[:, k])
            np.maximum.at(bin_hi[:, k], key, hi[:, k])
        bin_lo, bin_hi = bin_lo.reshape(n, SAH_BINS, 3), bin_hi.reshape(n, SAH_BINS, 3)
        # Candidate b (1 .. BINS - 1): bins below b go left.
        left_area = half_area(np.minimum.accumulate(bin_lo, axis=1), np.maximum.accumulate(bin_hi, axis=1))[:, :-1]
        right_area = half_area(np.minimum.accumulate(bin_lo[:, ::-1], axis=1),
                                np.maximum.accumulate(bin_hi[:, ::-1], axis=1))[:, ::-1][:, 1:]
        left_weight = np.cumsum(bin_weight, axis=1)[:, :-1]
        right_weight = total[:, None] - left_weight
        cost = left_area * left_weight + right_area * right_weight
        valid = (left_weight > 0) & (right_weight > 0) & (left_weight <= cap) & (right_weight <= cap)
        cost = np.where(valid, cost, np.inf)
        candidate = np.argmin(cost, axis=1)
        candidate_cost = cost[np.arange(n), candidate]
        better = candidate_cost < best_cost
        best_cost[better], best_axis[better], best_bin[better] = candidate_cost[better], axis, candidate[better] + 1
    # No valid candidate (all centres in one bin, or the cap): half the clusters each side.
    found = np.isfinite(best_cost)
    goes_left = np.where(found[node], bins[np.arange(len(ids)), best_axis[node]] < best_bin[node],
                         position - starts[node] < (counts // 2)[node])
    left = np.add.reduceat(goes_left.astype(np.int64), offsets)
    # Stable partition of each range: its left clusters first, each side in its old order.
    rank_left = np.cumsum(goes_left) - 1
    rank_right = np.cumsum(~goes_left) - 1
    rank_left -= np.repeat(rank_left[offsets] + 1 - goes_left[offsets], counts)
    rank_right -= np.repeat(rank_right[offsets] + 1 - (~goes_left)[offsets], counts)
    order[np.where(goes_left, starts[node] + rank_left, starts[node] + left[node] + rank_right)] = ids
    return left


def half_area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    d = np.maximum(hi - lo, 0.0).astype(np.float64)  # an empty box (inf, -inf) has area 0
    return d[..., 0] * d[..., 1] + d[..., 1] * d[..., 2] + d[..., 2] * d[..., 0]


# -- Morton codes and splits -----------------------------------------------------------------
def _morton_split(codes: np.ndarray, starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Size of the left child of each range of the sorted ``codes``: where the highest
    differing code bit flips (the middle if all codes are equal)."""
    first, last = codes[starts], codes[starts + counts - 1]
    differ = first ^ last
    bit = np.floor(np.log2(np.maximum(differ, 1).astype(np.float64))).astype(np.uint64)
    bit -= ((differ >> bit) == 0).astype(np.uint64)  # the float conversion rounded up to 2**bit
    left = np.searchsorted(codes, (last >> bit) << bit) - starts
    return np.where(differ == 0, counts // 2, left)


def morton_codes(points: np.ndarray) -> np.ndarray:
    """63-bit Morton codes of points quantised on a 2**21 grid over their bounds."""
    lo = points.min(axis=0)
    extent = np.maximum(points.max(axis=0) - lo, np.float32(1e-30))
    scale = (2 ** MORTON_BITS - 1) / extent.astype(np.float64)
    grid = ((points - lo) * scale).astype(np.uint64)
    grid = np.minimum(grid, np.uint64(2 ** MORTON_BITS - 1))
    return (_spread_bits(grid[:, 0]) << np.uint64(2)) | (_spread_bits(grid[:, 1]) << np.uint64(1)) \
        | _spread_bits(grid[:, 2])


# Interleave: bit i of a 21-bit integer moves to bit 3i (the classic shift-and-mask ladder).
_SPREAD = [(32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
           (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)]


def _spread_bits(v: np.ndarray) -> np.ndarray:
    for shift, mask in _SPREAD:
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v
