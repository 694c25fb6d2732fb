"""Guide tables for the CDF searches of the samplers (Chen and Asau's cutpoint method).

A sample's place in a CDF of n steps is "the largest i in [0, n) with cdf[i] <= x"
(fsgl.envmap.cdf_search; ENV_SEARCH in glsl/common/cdf_search.glsl), a binary search
of log2(n) dependent texel fetches: 11 for fs-product's 2048 blocks, 12 for a 4096-column
map row. When x is a monotone function x(t) of a uniform t (t itself, or a + t(b − a)),
the guide of the search holds its answers at the G + 1 points t = k/G, k = 0 … G: for t in
[k/G, (k + 1)/G] the answer lies in [guide[k], guide[k + 1]], since the answer grows with
x and x with t. A search over those steps alone (ENV_GUIDED_SEARCH) then finds exactly what
the whole search finds, in about log2(n/G + 1) fetches where the CDF is even and in none
where one step holds many of the points (a lamp, a sun).

G is a power of two, so k/G and t·G are exact in float32, and the GLSL's k = ⌊t·G⌋
satisfies k/G <= t < (k + 1)/G to the bit; the points x(k/G) are computed here in the
float32 operations, in the order, of the shader's x(t).
"""

from __future__ import annotations

import numpy as np

from fsgl.envmap import cdf_search
from fsgl.shared_constants import BLOCK_GUIDE_CELLS, CDF_GUIDE_CELLS

CHUNK_ENTRIES = 1 << 18  # CDF entries a step of cdf_guides: a MiB of temporaries, so a map's tables stay below its size


def guide_points(cells: int) -> np.ndarray:
    """(cells + 1,) float32: k / cells, exact."""
    return (np.arange(cells + 1) / cells).astype(np.float32)


def cdf_guides(cdfs: np.ndarray, counts: int | np.ndarray | None = None, cells: int = CDF_GUIDE_CELLS,
               out: np.ndarray | None = None) -> np.ndarray:
    """(R, cells + 1) float32 guides (exact integers) of R float32 CDFs ``cdfs`` (R, >= n + 1)
    searched at x = t: entry k of row r is cdf_search(cdfs[r], counts[r], k / cells).
    ``counts``: each row's steps (one for all, or per row; None: all of a row's entries).
    ``out``: where to write them (a view of a larger table)."""
    cdfs = np.atleast_2d(cdfs)
    rows, width = cdfs.shape
    counts = np.broadcast_to(np.asarray(width - 1 if counts is None else counts, np.int64), (rows,))
    out = np.empty((rows, cells + 1), np.float32) if out is None else out
    chunk = max(1, CHUNK_ENTRIES // width)  # rows at a time: a large map's CDFs are 0.5 GiB
    for first in range(0, rows, chunk):
        part = slice(first, first + chunk)
        out[part] = _guides(np.asarray(cdfs[part], np.float32), counts[part], cells)
    return out


def _guides(cdfs: np.ndarray, counts: np.ndarray, cells: int) -> np.ndarray:
    rows, width = cdfs.shape
    # cdf[i] <= k/G  <=>  ceil(cdf[i]·G) <= k (exact in float32: G is a power of two), so the
    # number of steps 1 <= i < count at or below k/G is a running sum of those ceilings' counts.
    bins = np.ceil(cdfs[:, 1:] * np.float32(cells))
    np.clip(bins, 0, cells + 1, out=bins)
    bins[np.arange(1, width)[None, :] >= counts[:, None]] = cells + 1  # past the row's steps: below no point
    index = bins.astype(np.int32)
    index += (np.arange(rows, dtype=np.int32) * (cells + 2))[:, None]  # each row its own bins
    histogram = np.bincount(index.reshape(-1), minlength=rows * (cells + 2)).reshape(rows, cells + 2)
    below = np.cumsum(histogram[:, :cells + 1], axis=1)
    return np.minimum(below, counts[:, None] - 1)


def segment_guides(cdfs: np.ndarray, edges: np.ndarray, cells: int = BLOCK_GUIDE_CELLS) -> np.ndarray:
    """(R, S, cells + 1) uint16 guides of the searches within the S segments [edges[j],
    edges[j + 1]) of each row's CDF, at x = a + t(b − a) with a, b the CDF at the segment's
    ends (fs-product's column inside a block, glsl/sampling/fs_product.glsl): entry k of
    (r, j) is cdf_search(cdfs[r, edges[j]:], edges[j + 1] − edges[j], x(k / cells)), counted
    from the segment's first step."""
    cdfs = np.asarray(cdfs, np.float32)
    first, end = edges[:-1], edges[1:]
    t = guide_points(cells)
    out = np.empty((len(cdfs), len(first), cells + 1), np.uint16)  # a block is at most 65536 columns
    for r, cdf in enumerate(cdfs):
        a, b = cdf[first], cdf[end]
        x = (a[:, None] + t[None, :] * (b - a)[:, None]).astype(np.float32)  # float32 throughout, as the GLSL
        # The whole row's answer is at least the segment's first step (cdf[first] = a <= x);
        # the segment's is that answer, at most its last step.
        found = cdf_search(cdf, len(cdf) - 1, x.reshape(-1)).reshape(x.shape)
        out[r] = np.minimum(found, end[:, None] - 1) - first[:, None]
    return out
