"""The guide tables of the CDF searches (fsgl/cdf_guide.py) change no sample: a guided
search finds what the whole search finds, in numpy and in GLSL (glsl/common/cdf_search.glsl),
on CDFs with runs of empty steps, one step that holds everything, and points at the
guides' own cell edges and just below them."""

from __future__ import annotations

import numpy as np
import pytest

from fsgl.cdf_guide import cdf_guides, guide_points, segment_guides
from fsgl.envmap import cdf_search
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_FREE
from fsgl.shared_constants import BELOW_ONE
from conftest import KERNELS

CELLS = 16


def cdf_of(weights: np.ndarray) -> np.ndarray:
    cdf = np.zeros(len(weights) + 1)
    cdf[1:] = np.cumsum(weights) / weights.sum()
    cdf[-1] = 1.0
    return cdf.astype(np.float32)


def awkward_cdfs(rng: np.random.Generator) -> list[np.ndarray]:
    """Even, spiky with empty runs, everything in one step (first, middle, last), one step."""
    spiky = rng.random(300) ** 8 * (rng.random(300) < 0.4)
    spiky[7] += 1e-3
    spike = np.zeros(200)
    cdfs = [cdf_of(np.ones(100)), cdf_of(spiky), cdf_of(np.ones(1))]
    for at in (0, 99, 199):
        one = spike.copy()
        one[at] = 1.0
        cdfs.append(cdf_of(one))
    return cdfs


def points(rng: np.random.Generator, cells: int) -> np.ndarray:
    """float32 t: random, every cell edge k/G, just below each, the largest below 1."""
    edges = guide_points(cells)[:-1]
    return np.concatenate([rng.random(500).astype(np.float32), edges,
                           np.nextafter(edges[1:], np.float32(0)), [np.float32(BELOW_ONE)]])


def guided(cdf: np.ndarray, steps: int, guide: np.ndarray, t: np.float32, x: np.float32, cells: int) -> int:
    """ENV_GUIDED_SEARCH in numpy."""
    k = min(int(t * np.float32(cells)), cells - 1)
    first, last = int(guide[k]), int(guide[k + 1])
    return first + int(cdf_search(cdf[first:], last + 1 - first, x))


def test_the_guide_holds_the_searches_answers_at_its_points():
    rng = np.random.default_rng(3)
    for cdf in awkward_cdfs(rng):
        steps = len(cdf) - 1
        guide = cdf_guides(cdf, cells=CELLS)[0]
        assert np.array_equal(guide, cdf_search(cdf, steps, guide_points(CELLS)))


def test_per_row_counts_leave_the_rows_tails_out():
    rng = np.random.default_rng(4)
    cdfs = np.ones((3, 40), np.float32)
    counts = np.array([39, 12, 1])
    for row, count in enumerate(counts):
        cdfs[row, :count + 1] = cdf_of(rng.random(count))
    guides = cdf_guides(cdfs, counts, CELLS)
    for row, count in enumerate(counts):
        assert np.array_equal(guides[row], cdf_search(cdfs[row], count, guide_points(CELLS)))


def test_a_guided_search_finds_what_the_whole_search_finds():
    rng = np.random.default_rng(5)
    for cdf in awkward_cdfs(rng):
        steps = len(cdf) - 1
        guide = cdf_guides(cdf, cells=CELLS)[0]
        for t in points(rng, CELLS):
            assert guided(cdf, steps, guide, t, t, CELLS) == cdf_search(cdf, steps, t)


def test_segment_guides_bracket_the_search_inside_each_segment():
    """fs-product's column search: x = a + t(b − a) inside a block's columns."""
    rng = np.random.default_rng(6)
    weights = rng.random((4, 96)) ** 8 * (rng.random((4, 96)) < 0.5)
    weights[:, 40:60] = 0.0  # a segment with no light at all
    weights[:, 0] += 1e-6
    cdfs = np.stack([cdf_of(w) for w in weights])
    edges = np.array([0, 16, 40, 60, 61, 96])
    guides = segment_guides(cdfs, edges, CELLS)
    for row, cdf in enumerate(cdfs):
        for j, (c0, c1) in enumerate(zip(edges[:-1], edges[1:])):
            a, b = cdf[c0], cdf[c1]
            for t in points(rng, CELLS)[::5]:
                x = np.float32(a + t * np.float32(b - a))
                whole = int(cdf_search(cdf[c0:], c1 - c0, x))
                assert guided(cdf[c0:], c1 - c0, guides[row, j], t, x, CELLS) == whole


@pytest.mark.parametrize("cells", [CELLS, 256])
def test_the_glsl_guided_search_finds_what_the_whole_search_finds(gl_ctx, cells):
    program = ShaderLoader(gl_ctx).compute(str(KERNELS / "cdf_search.comp"))
    rng = np.random.default_rng(7)
    for cdf in awkward_cdfs(rng):
        steps = len(cdf) - 1
        t = points(rng, cells)
        pairs = np.stack([t, t], axis=1).astype(np.float32)
        buffers = [gl_ctx.buffer(cdf.tobytes()), gl_ctx.buffer(cdf_guides(cdf, cells=cells)[0].tobytes()),
                   gl_ctx.buffer(pairs.tobytes()), gl_ctx.buffer(reserve=8 * len(t))]
        try:
            for binding, buffer in enumerate(buffers, BINDING_FREE):
                buffer.bind_to_storage_buffer(binding)
            program["point_count"], program["steps"], program["cells"] = len(t), steps, cells
            program.run(-(-len(t) // 64))
            found = np.frombuffer(buffers[-1].read(), np.int32).reshape(-1, 2)
        finally:
            for buffer in buffers:
                buffer.release()
        expected = cdf_search(cdf, steps, t)
        assert np.array_equal(found[:, 0], expected)
        assert np.array_equal(found[:, 1], expected)
