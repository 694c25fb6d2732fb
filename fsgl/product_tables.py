"""Tables for sampling the environment times the cosine, per normal: `fs-product`'s grid.

The integrand of direct light on a diffuse surface is L(ω)·max(0, n·ω) (times the albedo
and visibility). `env` samples L alone, so half its samples fall below the surface and the
rest ignore the cosine; the paper fills a grid with L·cos per pixel (1024 lookups). These
tables do that once per map, for every normal at once, on a coarse grid:

- Blocks: the map's W × (H − 1) interpolation cells (SamplingTables) in BR × BC blocks of
  whole cells (BLOCK_ROWS × BLOCK_COLUMNS, fewer on a small map). Block (i, j) holds the
  cell rows ⌊i(H − 1)/BR⌋ … ⌊(i + 1)(H − 1)/BR⌋ − 1 and cell columns ⌊jW/BC⌋ … likewise.
  ``block_probability`` is each block's probability under the map's own density (env's).
- Normal bins: the octahedral map of the unit sphere in the map's frame (y up at the
  square's centre), NORMAL_BINS a side (odd, so that straight up is a bin's centre).
- Product weight of block b for normal bin n: ½(P(b) + B(b)) · c(n, b). B(b) is the
  block's share of the map's power averaged over the red, green and blue channels: with
  P alone (luminance) a warm sun would take nearly every sample, and the blue of the sky,
  which comes from the sky alone, would get few. c is the block's root mean square cosine
  for the bin's centre normal n_c, sqrt(n_cᵀ E[ωωᵀ] n_c) under env's density in the block
  (0 where its mean direction is below the normal's horizon), plus COSINE_MARGIN times
  ĉ(n, b), an upper bound of max(0, n'·ω) over every normal n' of the bin and every
  direction ω of the block, from bounding cones: cos(max(0, ∠(centres) − r_bin −
  r_block)), 0 past 90°. The bound makes the density positive wherever any normal of the
  bin sees light, so the estimate is unbiased, and a sample's weight L·cos/p is bounded
  (at most 1/COSINE_MARGIN times what the bound alone would give it: no fireflies). The
  root mean square is the share of samples that minimises the estimate's second moment
  when samples follow env inside their block: the mean alone would starve a block near the
  horizon, whose cosine varies most, and the bound alone gave such a block up to twice its
  light's share. The twin's mean error on 11 random normals, against the bound alone:
  interior map 0.52x, night 0.71x; straight up, a ground's normal, 0.60x and 0.98x.
- The sampled weights: a defensive mixture (_defensive_cdf) of those and of those clamped at
  CLAMP times their mean, so that the sky that lights a sun's shadows keeps samples.
- ``block_cdf``: per normal bin, the CDF of those weights over the blocks in serpentine
  order (block rows top to bottom, even rows left to right, odd rows back), so that
  systematic sampling along it is stratified over the sphere as error diffusion along the
  paper's serpentine is. A bin that sees no light has an all-zero CDF.
- ``block_guide``: per normal bin, its block_cdf's guide table (fsgl/cdf_guide.py), so
  that the GLSL finds a sample's block in a few steps of the CDF instead of a binary
  search over all of them.
- ``row_cdf``: per block, the CDF over its cell rows of their probability within the block,
  ``row_stride`` entries each (the most rows a block has, plus one); ``row_guide`` its
  guides, and ``column_guide`` (BlockSummary's, from the whole map's conditional CDFs)
  those of the column search inside a block, per cell row and block column.

A sample's density is P_n(b)/P(b) times env's density at it: within its block it follows
the map's own density.

- Light blocks, for glossy pixels (fsgl/sampling/light_blocks.py): the PRODUCT_LIGHT_BLOCKS
  blocks of the largest P(b) (a sun, lamps, windows), in block order, and each one's
  direction (``light_directions``, the map's frame): the mean of its texels' directions
  weighted by their power, i.e. where its light is. A glossy pixel weighs each by its
  lobe there, which the cosine bound of a normal bin cannot do. ``light_slots`` maps a
  block to its place among them (−1 for the others): a sample's light density looks its
  block up in one read, not in a binary search over the light blocks.

The GLSL twin reads the tables packed into one buffer (``packed``: block_probability,
row_cdf and the guides of rows and columns, block_cdf and its guides, light_blocks,
light_directions, the map's power and light_slots, in that order).
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fsgl.cdf_guide import cdf_guides, segment_guides
from fsgl.envmap import LUMINANCE, SamplingTables, cdf_remainder, cdf_search, luminance, uv_to_direction
from fsgl.shared_constants import BLOCK_GUIDE_CELLS, PRODUCT_LIGHT_BLOCKS

BLOCK_ROWS = 32
BLOCK_COLUMNS = 64
NORMAL_BINS = 65      # 3° bins: 33 (6°) loosened the cosine bound enough to double the error at a horizon
BOUNDARY_POINTS = 16  # per edge of a block or bin, for its bounding cone
DEFENSIVE = 0.7       # the share of a bin's samples that follow the product unclamped
CLAMP = 4.0           # the rest follow the product clamped at this many times its mean
COSINE_MARGIN = 0.1   # of the cosine's bound in a block's weight, beside its RMS (0.03 with the RMS, 0.02 and 0.3 with the mean: noisier)


def octahedral_encode(n: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) -> [0, 1]² of the octahedral map around +y (the map's up):
    (x, z) / (|x| + |y| + |z|), the lower half folded over the diamond's edges."""
    n = np.asarray(n, np.float64)
    p = n[..., [0, 2]] / np.abs(n).sum(axis=-1, keepdims=True)
    sign = np.where(p >= 0, 1.0, -1.0)
    folded = (1.0 - np.abs(p[..., ::-1])) * sign
    return np.where(n[..., 1:2] < 0, folded, p) * 0.5 + 0.5


def octahedral_decode(e: np.ndarray) -> np.ndarray:
    """[0, 1]² (..., 2) -> unit vectors, the inverse of octahedral_encode."""
    p = np.asarray(e, np.float64) * 2.0 - 1.0
    y = 1.0 - np.abs(p).sum(axis=-1)
    sign = np.where(p >= 0, 1.0, -1.0)
    p = np.where(y[..., None] < 0, (1.0 - np.abs(p[..., ::-1])) * sign, p)
    v = np.stack([p[..., 0], y, p[..., 1]], axis=-1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def normal_bin(n_local: np.ndarray, bins: int = NORMAL_BINS) -> np.ndarray:
    """Flat bin index (row-major over the octahedral square's (x, z) cells) of map-frame normals."""
    e = octahedral_encode(n_local).astype(np.float32)
    cell = np.minimum((e * np.float32(bins)).astype(np.int64), bins - 1)
    return cell[..., 0] * bins + cell[..., 1]


def _cone(centre: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    """Half-angles of cones around ``centre`` (..., 3) that hold the regions whose outlines are
    sampled in ``boundary`` (..., K, 3), widened by the largest gap between outline samples
    (a point of the outline is that close to a sample)."""
    angles = np.arccos(np.clip(np.einsum("...k,...jk->...j", centre, boundary), -1.0, 1.0))
    gaps = np.arccos(np.clip(np.einsum("...jk,...jk->...j", boundary, np.roll(boundary, 1, axis=-2)), -1.0, 1.0))
    return angles.max(axis=-1) + gaps.max(axis=-1)


def _outline(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(..., 4·BOUNDARY_POINTS, 2) points around the rectangles [lo, hi] (..., 2), in order."""
    t = np.linspace(0.0, 1.0, BOUNDARY_POINTS, endpoint=False)[:, None]
    corners = [np.stack([lo[..., 0], lo[..., 1]], -1), np.stack([hi[..., 0], lo[..., 1]], -1),
               np.stack([hi[..., 0], hi[..., 1]], -1), np.stack([lo[..., 0], hi[..., 1]], -1)]
    edges = [a[..., None, :] * (1 - t) + b[..., None, :] * t for a, b in zip(corners, corners[1:] + corners[:1])]
    return np.concatenate(edges, axis=-2)


def bin_cones(bins: int = NORMAL_BINS) -> tuple[np.ndarray, np.ndarray]:
    """(bins², 3) centre normals and (bins²,) cone half-angles of the normal bins."""
    index = np.arange(bins)
    lo = np.stack(np.meshgrid(index, index, indexing="ij"), -1).reshape(-1, 2) / bins
    hi = lo + 1.0 / bins
    centres = octahedral_decode((lo + hi) / 2)
    return centres, _cone(centres, octahedral_decode(_outline(lo, hi)))


def block_edges(cells: int, blocks: int) -> np.ndarray:
    """The first cell of each block and the end: ⌊i·cells/blocks⌋, i = 0 … blocks."""
    return np.arange(blocks + 1) * cells // blocks


def serpentine_blocks(rows: int, columns: int) -> np.ndarray:
    """Row-major block indices in serpentine order."""
    blocks = np.arange(rows * columns).reshape(rows, columns)
    blocks[1::2] = blocks[1::2, ::-1]
    return blocks.reshape(-1)


@dataclass(frozen=True)
class BlockSummary:
    """What ProductTables needs of a map's SamplingTables: the marginal CDF and the
    conditional CDFs at the block columns' edges. Small (H × 65 floats), so a renderer keeps
    it for a lazy build instead of the whole tables (1 GiB for a 16384 × 8192 map)."""

    marginal_cdf: np.ndarray          # (H,) float32
    conditional_at_edges: np.ndarray  # (H − 1, BC + 1) float32
    column_guide: np.ndarray          # (H − 1, BC, BLOCK_GUIDE_CELLS + 1) uint16, segment_guides
    width: int                        # W, the map's cell columns
    blocks: tuple[int, int]           # (BR, BC)

    @staticmethod
    def of(tables: SamplingTables) -> "BlockSummary":
        h, w = tables.node_pdf.shape
        blocks = min(BLOCK_ROWS, h - 1), min(BLOCK_COLUMNS, w)
        edges = block_edges(w, blocks[1])
        return BlockSummary(tables.marginal_cdf, np.ascontiguousarray(tables.conditional_cdf[:, edges]),
                            segment_guides(tables.conditional_cdf, edges), w, blocks)


@dataclass(frozen=True)
class ProductTables:
    block_probability: np.ndarray  # (BR·BC,) float32, row-major blocks
    row_cdf: np.ndarray            # (BR·BC, row_stride) float32
    row_guide: np.ndarray          # (BR·BC, BLOCK_GUIDE_CELLS + 1) float32, row_cdf's guides
    column_guide: np.ndarray       # (H − 1, BC, BLOCK_GUIDE_CELLS + 1) uint16 (BlockSummary's)
    block_cdf: np.ndarray          # (bins², BR·BC + 1) float32, serpentine order
    block_guide: np.ndarray        # (bins², CDF_GUIDE_CELLS + 1) float32, block_cdf's guides (fsgl/cdf_guide.py)
    blocks: tuple[int, int]        # (BR, BC)
    bins: int
    light_blocks: np.ndarray       # (K,) int64, the most probable blocks, ascending
    light_directions: np.ndarray   # (K, 3) float32, where each one's light is (map frame)
    power: float                   # ∫ luminance(L) dω over the map, the texels' sum

    @property
    def row_stride(self) -> int:
        return self.row_cdf.shape[1]

    @cached_property
    def light_slots(self) -> np.ndarray:
        """(BR·BC,) int64: each block's index in ``light_blocks``, −1 if it is not one."""
        slots = np.full(self.blocks[0] * self.blocks[1], -1, np.int64)
        slots[self.light_blocks] = np.arange(len(self.light_blocks))
        return slots

    @staticmethod
    def of(tables: SamplingTables, radiance: np.ndarray, bins: int = NORMAL_BINS) -> "ProductTables":
        """The tables of a map's radiance (H, W, 3) and its SamplingTables."""
        return ProductTables.from_summary(BlockSummary.of(tables), radiance, bins)

    @staticmethod
    def from_summary(summary: "BlockSummary", radiance: np.ndarray, bins: int = NORMAL_BINS) -> "ProductTables":
        """The tables from what they need of the SamplingTables (BlockSummary) and the radiance."""
        cell_rows, w = len(summary.marginal_cdf) - 1, summary.width
        br, bc = summary.blocks
        row_edges, col_edges = block_edges(cell_rows, br), block_edges(w, bc)
        marginal = summary.marginal_cdf.astype(np.float64)
        conditional = summary.conditional_at_edges.astype(np.float64)
        # Probability of the cells of row k in block column j: P(row k) · (its conditional's share).
        row_share = np.diff(marginal)[:, None] * np.diff(conditional, axis=1)
        sums = np.add.reduceat(row_share, row_edges[:-1], axis=0)  # (br, bc)
        stride = int(np.diff(row_edges).max()) + 1
        row_cdf = np.zeros((br, bc, stride))
        for i in range(br):
            k0, k1 = row_edges[i], row_edges[i + 1]
            cumulative = np.cumsum(row_share[k0:k1], axis=0)
            with np.errstate(divide="ignore", invalid="ignore"):
                cdf = np.where(sums[i] > 0, cumulative / sums[i], (np.arange(1, k1 - k0 + 1) / (k1 - k0))[:, None])
            cdf[-1] = 1.0
            row_cdf[i, :, 1:k1 - k0 + 1] = cdf.T
            row_cdf[i, :, k1 - k0 + 1:] = 1.0
        probability = sums.reshape(-1)
        shares, means, squares = _block_moments(radiance, row_edges, col_edges)
        v_edges, u_edges = row_edges / cell_rows, (col_edges + 0.5) / w
        weights = _cosine_weights(means, squares, v_edges, u_edges, bins)
        weights *= (0.5 * (probability + shares)).astype(np.float32)[None, :]
        cdf = _defensive_cdf(weights[:, serpentine_blocks(br, bc)])
        probability = probability.astype(np.float32)
        lights = np.sort(np.argsort(-probability, kind="stable")[:min(PRODUCT_LIGHT_BLOCKS, br * bc)])
        row_cdf = row_cdf.reshape(br * bc, stride).astype(np.float32)
        row_counts = np.repeat(np.diff(row_edges), bc)
        return ProductTables(probability, row_cdf, cdf_guides(row_cdf, row_counts, BLOCK_GUIDE_CELLS),
                             summary.column_guide, cdf, cdf_guides(cdf), (br, bc), bins,
                             lights, _light_directions(means[lights], lights, v_edges, u_edges, bc),
                             _power(radiance))

    def block_points(self, tables: SamplingTables, block: np.ndarray, remainder: np.ndarray,
                     column_xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points of ``block`` (row-major, per point) by env's density restricted to it: the
        cell row from the block's row CDF at ``remainder``, the column from env's conditional
        CDF of that row restricted to the block's columns at ``column_xi``, the point in the
        cell as env places it. (u, v) (n, 2) and env's (u, v) density there
        (product_block_point in glsl/sampling/fs_product.glsl)."""
        h, w = tables.node_pdf.shape
        br, bc = self.blocks
        i, j = block // bc, block % bc
        row_edges, col_edges = block_edges(h - 1, br), block_edges(w, bc)
        k0, k1, c0, c1 = row_edges[i], row_edges[i + 1], col_edges[j], col_edges[j + 1]
        n = len(block)
        rows, cols = np.empty(n, np.int64), np.empty(n, np.int64)
        dv, du = np.empty(n, np.float32), np.empty(n, np.float32)
        for m in range(n):
            row_cdf = self.row_cdf[block[m]]
            r = int(cdf_search(row_cdf, k1[m] - k0[m], remainder[m]))
            dv[m] = cdf_remainder(remainder[m], row_cdf[r], row_cdf[r + 1])
            rows[m] = k0[m] + r
            conditional = tables.conditional_cdf[rows[m]]
            a, b = conditional[c0[m]], conditional[c1[m]]
            x = np.float32(a + np.float32(column_xi[m]) * np.float32(b - a))
            col = c0[m] + int(cdf_search(conditional[c0[m]:], c1[m] - c0[m], x))
            du[m] = cdf_remainder(x, conditional[col], conditional[col + 1])
            cols[m] = col
        return tables.cell_point(rows, cols, dv, du)

    def block_of(self, tables: SamplingTables, uv: np.ndarray) -> np.ndarray:
        """The block (row-major) of each map (u, v) (n, 2): its interpolation cell's, as
        cell_point places points (x = u·W − ½, y = v·(H − 1))."""
        h, w = tables.node_pdf.shape
        br, bc = self.blocks
        row = np.clip((uv[:, 1].astype(np.float32) * np.float32(h - 1)).astype(np.int64), 0, h - 2)
        col = np.floor(uv[:, 0].astype(np.float32) * np.float32(w) - np.float32(0.5)).astype(np.int64)
        col = np.where(col < 0, col + w, np.minimum(col, w - 1))
        # the block whose first row (column) is the last one at or before the cell's
        return ((row + 1) * br - 1) // (h - 1) * bc + ((col + 1) * bc - 1) // w

    def _parts(self) -> dict[str, np.ndarray]:
        """The tables in the order ``packed`` lays them out, each flat float32."""
        return {"block_probability": self.block_probability, "row_cdfs": self.row_cdf.reshape(-1),
                "row_guides": self.row_guide.reshape(-1),
                "column_guides": self.column_guide.reshape(-1).astype(np.float32),
                "block_cdfs": self.block_cdf.reshape(-1), "block_guides": self.block_guide.reshape(-1),
                "lights": self.light_blocks.astype(np.float32),
                "light_directions": self.light_directions.reshape(-1), "power": np.array([self.power], np.float32),
                "light_slots": self.light_slots.astype(np.float32)}

    def offsets(self) -> dict[str, int]:
        """Where each table starts in ``packed``, in entries: the GLSL reads them as the
        uniforms ``product_<name>`` (glsl/sampling/fs_product.glsl), so that the layout is
        written here alone. block_probability starts at 0."""
        starts, at = {}, 0
        for name, part in self._parts().items():
            starts[name] = at
            at += len(part)
        del starts["block_probability"]
        return starts

    def packed(self) -> np.ndarray:
        """One float32 buffer: block_probability, row_cdf, row_guide, column_guide, block_cdf,
        block_guide (the guides exact as float32), light_blocks (likewise), light_directions,
        power, light_slots (likewise), at ``offsets`` (glsl/sampling/fs_product.glsl)."""
        return np.concatenate(list(self._parts().values()))


# The tables of the maps rendered last, per process: building them takes 1-3 s on 2 cores,
# and a process that makes many Renderers of one map (fsgl batch over scenes, the tests)
# would pay that for each. Keyed by a digest of the radiance (scale and repairs applied), so
# that a changed map is never served stale tables; each entry holds ~34 MB.
CACHED_MAPS = 2
_cache: "OrderedDict[tuple[bytes, int], ProductTables]" = OrderedDict()


def cached_product_tables(summary: "BlockSummary", radiance: np.ndarray, bins: int = NORMAL_BINS) -> ProductTables:
    """ProductTables.from_summary, built once per map (of the CACHED_MAPS seen last) in a process."""
    digest = hashlib.blake2b(np.ascontiguousarray(radiance).view(np.uint8).reshape(-1), digest_size=16)
    digest.update(repr(radiance.shape).encode())
    key = (digest.digest(), bins)
    if key in _cache:
        _cache.move_to_end(key)
        return _cache[key]
    tables = ProductTables.from_summary(summary, radiance, bins)
    _cache[key] = tables
    while len(_cache) > CACHED_MAPS:
        _cache.popitem(last=False)
    return tables


def _defensive_cdf(product: np.ndarray) -> np.ndarray:
    """(bins², B + 1) float32 CDFs, per bin (row), of a DEFENSIVE share of the weights as the
    product has them and the rest clamped at CLAMP times their mean over the blocks the bin
    sees, each part normalised: a sun keeps most samples, and the sky, all that lights the
    sun's shadows, keeps at least about 1 − DEFENSIVE of them (with the product alone,
    shadows under a sun were the noisiest pixels). All zero for a bin that sees nothing. Overwrites ``product``."""
    totals = product.sum(axis=1, dtype=np.float64)
    seen = np.maximum(np.count_nonzero(product, axis=1), 1)
    lit = totals > 0
    clamped = np.minimum(product, (CLAMP * totals / seen).astype(np.float32)[:, None])
    clamped_totals = clamped.sum(axis=1, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        product *= np.where(lit, DEFENSIVE / totals, 0.0).astype(np.float32)[:, None]
        clamped *= np.where(lit, (1 - DEFENSIVE) / clamped_totals, 0.0).astype(np.float32)[:, None]
    product += clamped
    cdf = np.zeros((len(product), product.shape[1] + 1))
    np.cumsum(product, axis=1, dtype=np.float64, out=cdf[:, 1:])
    with np.errstate(divide="ignore", invalid="ignore"):
        cdf /= np.where(lit, cdf[:, -1], 1.0)[:, None]
    cdf[lit, -1] = 1.0
    return cdf.astype(np.float32)


def _power(radiance: np.ndarray) -> float:
    """∫ luminance(L) dω: the texels' luminance times their solid angle, summed."""
    h, w = radiance.shape[:2]
    sin_theta = np.sin(np.arange(h) * (math.pi / (h - 1)))
    rows = luminance(radiance).astype(np.float64).sum(axis=1)
    return float(rows @ sin_theta * (2 * math.pi / w) * (math.pi / (h - 1)))


def _light_directions(means: np.ndarray, blocks: np.ndarray, v_edges: np.ndarray, u_edges: np.ndarray,
                      columns: int) -> np.ndarray:
    """(K, 3) float32: the blocks' mean directions (``means``, _block_moments) made unit,
    or the block's centre where it holds no light."""
    out = np.empty((len(blocks), 3))
    for n, (block, mean) in enumerate(zip(blocks, means)):
        if not np.linalg.norm(mean) > 1e-12:
            i, j = divmod(int(block), columns)
            mean = uv_to_direction(np.array([(u_edges[j] + u_edges[j + 1]) / 2, (v_edges[i] + v_edges[i + 1]) / 2]))
        out[n] = mean / np.linalg.norm(mean)
    return out.astype(np.float32)


def _block_moments(radiance: np.ndarray, row_edges: np.ndarray,
                   col_edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Over the texel rows and columns that each block's cells start at, weighted by sin θ:
    (BR·BC,) the block's share of the map's power, the mean over the three channels, and
    under luminance (env's density, as texels see it) its directions' mean ω̄ (BR·BC, 3)
    and mean of ωωᵀ (BR·BC, 3, 3), zero where the block holds no light. A block row at a
    time: little memory."""
    h, w = radiance.shape[:2]
    theta = np.arange(h) * (math.pi / (h - 1))
    phi = 2 * math.pi * (np.arange(w) + 0.5) / w
    # uv_to_direction is (sin φ sin θ, cos θ, −cos φ sin θ): each component a function of φ
    # times one of θ, so a column's sums over its rows come first.
    of_phi = np.stack([np.sin(phi), np.ones(w), -np.cos(phi)], -1)  # (W, 3)
    power = np.empty((len(row_edges) - 1, len(col_edges) - 1, 3))
    first = np.zeros((len(row_edges) - 1, len(col_edges) - 1, 3))
    second = np.zeros((len(row_edges) - 1, len(col_edges) - 1, 3, 3))
    for i, (k0, k1) in enumerate(zip(row_edges[:-1], row_edges[1:])):
        rows = radiance[k0:k1].astype(np.float64)
        sin_t, cos_t = np.sin(theta[k0:k1]), np.cos(theta[k0:k1])
        power[i] = np.add.reduceat(np.einsum("rwc,r->wc", rows, sin_t), col_edges[:-1], axis=0)
        # np.einsum's own loops, not BLAS, here and in _cosine_weights: BLAS's kernels differ
        # with the thread count, and the tables must be the same in every process (fsgl batch).
        light = np.einsum("rwc,c->rw", rows, LUMINANCE.astype(np.float64)) * sin_t[:, None]  # (rows, W)
        of_theta = np.stack([sin_t, cos_t, sin_t], -1)  # (rows, 3)
        sums = np.einsum("rw,ri->wi", light, of_theta) * of_phi  # Σ light·ω per column
        pairs = np.einsum("rw,ri,rj->wij", light, of_theta, of_theta) * of_phi[:, :, None] * of_phi[:, None, :]
        totals = np.add.reduceat(light.sum(axis=0), col_edges[:-1])[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            first[i] = np.where(totals > 0, np.add.reduceat(sums, col_edges[:-1], axis=0) / totals, 0.0)
            second[i] = np.where(totals[:, :, None] > 0,
                                 np.add.reduceat(pairs, col_edges[:-1], axis=0) / totals[:, :, None], 0.0)
    totals = power.sum(axis=(0, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        shares = np.where(totals > 0, power / totals, 0.0)
    return shares.mean(axis=-1).reshape(-1), first.reshape(-1, 3), second.reshape(-1, 3, 3)


def _cosine_weights(means: np.ndarray, squares: np.ndarray, v_edges: np.ndarray, u_edges: np.ndarray,
                    bins: int) -> np.ndarray:
    """(bins², BR·BC) float32: the cosine factor c of each bin's weight for each block: for
    its centre normal n_c, the root mean square cosine sqrt(n_cᵀ E[ωωᵀ] n_c) where the mean
    direction is above the horizon (n_c·ω̄ > 0), else 0, plus COSINE_MARGIN times the bound ĉ."""
    normals, _ = bin_cones(bins)
    above = np.einsum("nk,bk->nb", normals, means) > 0.0
    pairs = (normals[:, :, None] * normals[:, None, :]).reshape(-1, 9)
    mean_squares = np.einsum("nk,bk->nb", pairs, squares.reshape(-1, 9))
    weights = np.sqrt(np.maximum(mean_squares, 0.0), where=above, out=np.zeros(above.shape))
    weights = weights.astype(np.float32)
    weights += np.float32(COSINE_MARGIN) * _cosine_bounds(v_edges, u_edges, bins)
    return weights


def _cosine_bounds(v_edges: np.ndarray, u_edges: np.ndarray, bins: int) -> np.ndarray:
    """(bins², BR·BC): the upper bound ĉ of the cosine between any normal of a bin and any
    direction of a block whose (u, v) spans the given edges (u may pass 1: it wraps)."""
    v_lo, u_lo = np.meshgrid(v_edges[:-1], u_edges[:-1], indexing="ij")
    v_hi, u_hi = np.meshgrid(v_edges[1:], u_edges[1:], indexing="ij")
    lo = np.stack([u_lo, v_lo], -1).reshape(-1, 2)
    hi = np.stack([u_hi, v_hi], -1).reshape(-1, 2)
    centres = uv_to_direction((lo + hi) / 2)
    block_radius = _cone(centres, uv_to_direction(_outline(lo, hi)))
    normals, bin_radius = bin_cones(bins)
    # cos(θ − R) = cos θ cos R + sin θ sin R for θ > R (else 1), 0 once θ − R passes 90°,
    # R = r_bin + r_block by the angle-sum rules: no trigonometry over the bins × blocks,
    # float32 (the cones' margins exceed its rounding), in place.
    a, b = bin_radius.astype(np.float32), block_radius.astype(np.float32)
    cos_r = np.outer(np.cos(a), np.cos(b)) - np.outer(np.sin(a), np.sin(b))
    sin_r = np.outer(np.sin(a), np.cos(b)) + np.outer(np.cos(a), np.sin(b))
    cos_theta = np.clip(normals.astype(np.float32) @ centres.T.astype(np.float32), -1.0, 1.0)
    near = cos_theta >= cos_r
    near |= np.add.outer(a, b) >= math.pi / 2
    bound = np.sqrt(np.maximum(1.0 - cos_theta * cos_theta, 0.0))
    bound *= sin_r
    cos_theta *= cos_r
    bound += cos_theta
    np.maximum(bound, 0.0, out=bound)
    bound[near] = 1.0
    return bound
