"""`fs-product`'s tables (fsgl/product_tables.py) and its numpy twin: the cosine bound is an
upper bound, the tables are distributions, and the estimate is unbiased for normals
that see a sun high, low and at their horizon. (Its GLSL twin, furnace and sun test:
test_samplers_gl.py and test_fs_mis.py.)"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from fsgl.envmap import EnvironmentMap, SamplingTables, luminance, uv_to_direction
from fsgl.product_tables import (COSINE_MARGIN, ProductTables, _block_moments, _cosine_bounds, _cosine_weights,
                                 bin_cones, block_edges, normal_bin, octahedral_decode, octahedral_encode)
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.sampling import fs_product
from fsgl.sampling.shading import EnvironmentSampling, PixelPass, ShadingPoint
from fsgl.scene import Environment, load_scene

SUN = np.array([-0.663, 0.643, 0.383])  # clear_sky.exr's sun, world (assets/README.md)


@pytest.fixture(scope="module")
def clear_sky() -> EnvironmentSampling:
    base = load_scene(DEFAULT_SCENE)
    return EnvironmentSampling(EnvironmentMap.load(replace(base.environment, path=ASSETS_DIR / "env" / "clear_sky.exr")))


def test_octahedral_map_round_trips_and_up_is_a_bin_centre():
    rng = np.random.default_rng(1)
    n = rng.normal(size=(1000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(octahedral_decode(octahedral_encode(n)), n, atol=1e-12)
    np.testing.assert_allclose(octahedral_encode(np.array([0.0, 1.0, 0.0])), [0.5, 0.5])


def test_cosine_bound_is_above_every_normal_and_direction_of_its_bin_and_block():
    h, w, bins = 65, 128, 9  # small, so that random pairs hit every corner of the cones
    rows, cols = block_edges(h - 1, 8), block_edges(w, 16)
    bounds = _cosine_bounds(rows / (h - 1), (cols + 0.5) / w, bins)
    rng = np.random.default_rng(2)
    n = rng.normal(size=(20000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    uv = rng.random((20000, 2))
    cell_row = np.minimum((uv[:, 1] * (h - 1)).astype(int), h - 2)
    cell_col = np.floor(uv[:, 0] * w - 0.5).astype(int) % w
    block = (np.searchsorted(rows, cell_row, side="right") - 1) * 16 + np.searchsorted(cols, cell_col, side="right") - 1
    cos = np.einsum("ij,ij->i", n, uv_to_direction(uv))
    bound = bounds[normal_bin(n, bins), block]
    assert np.all(np.maximum(cos, 0.0) <= bound + 1e-6)
    # and no trivial bound: 1 everywhere would be 0.75 above on average (measured: 0.31)
    assert np.mean(bound - np.maximum(cos, 0.0)) < 0.4


def test_cosine_weight_is_the_blocks_rms_cosine_and_positive_wherever_the_bin_sees_it():
    # c(n, b) = sqrt(E[(n_c·ω)²]) + COSINE_MARGIN·ĉ over the block's texels under luminance ×
    # sin θ where its mean direction is above n_c's horizon, else the margin alone.
    h, w, bins = 33, 64, 9
    rng = np.random.default_rng(5)
    radiance = rng.random((h, w, 3)).astype(np.float32) ** 4  # uneven, so the mean is not the centre
    rows, cols = block_edges(h - 1, 8), block_edges(w, 16)
    v_edges, u_edges = rows / (h - 1), (cols + 0.5) / w
    _, means, squares = _block_moments(radiance, rows, cols)
    weights = _cosine_weights(means, squares, v_edges, u_edges, bins)
    normals, _ = bin_cones(bins)
    margin = COSINE_MARGIN * _cosine_bounds(v_edges, u_edges, bins)
    texel_v, texel_u = np.meshgrid(np.arange(h) / (h - 1), (np.arange(w) + 0.5) / w, indexing="ij")
    directions = uv_to_direction(np.stack([texel_u, texel_v], -1))
    density = luminance(radiance) * np.sin(math.pi * texel_v)
    seen = 0
    for block in range(8 * 16):
        i, j = divmod(block, 16)
        d = directions[rows[i]:rows[i + 1], cols[j]:cols[j + 1]].reshape(-1, 3)
        p = density[rows[i]:rows[i + 1], cols[j]:cols[j + 1]].reshape(-1)
        cos = d @ normals.T  # (texels, bins)
        above = (p @ cos) / p.sum() > 0
        expected = np.where(above, np.sqrt((p @ cos ** 2) / p.sum()), 0.0)
        np.testing.assert_allclose(weights[:, block] - margin[:, block], expected, rtol=1e-5, atol=1e-6)
        seen += int(above.sum())
    assert 100 < seen < 8 * 16 * bins * bins
    # Unbiased: every pair where some normal of the bin may see the block keeps a weight.
    assert np.all(weights[margin > 0] > 0)


def test_tables_are_distributions(clear_sky):
    product = clear_sky.product
    assert product.block_probability.sum() == pytest.approx(1.0, abs=1e-5)
    for cdf in (product.block_cdf, product.row_cdf):
        assert np.all(np.diff(cdf, axis=1) >= 0)
    assert np.all(product.block_cdf[:, -1] == 1.0)  # every bin sees some of this sky
    assert np.all(product.row_cdf[:, -1] == 1.0)


def test_a_bin_that_sees_no_light_has_a_zero_cdf():
    rgb = np.zeros((32, 64, 3), np.float32)
    rgb[24:] = 1.0  # light from well below the horizon only
    tables = SamplingTables.build(EnvironmentMap(rgb).sampling_weights())
    product = ProductTables.of(tables, rgb)
    up = normal_bin(np.array([0.0, 1.0, 0.0]), product.bins)
    assert np.all(product.block_cdf[up] == 0.0)
    assert fs_product.sample_uv(tables, product, int(up), np.float32(0.5), np.full(4, 0.5, np.float32)) is None


NORMALS = {"up": (0.0, 1.0, 0.0), "at-the-sun": tuple(SUN), "sun-at-the-horizon": (0.6, 0.3, 0.74),
           "sun-below": (0.77, 0.05, 0.64)}


def exact_irradiance(env: EnvironmentMap, normals: np.ndarray) -> np.ndarray:
    """∫ L cos⁺ dω / π for each of the (K, 3) unit normals, (K, 3): the midpoint rule over a
    4× supersampled texel grid, its directions and radiance computed once for all K."""
    h, w = 4 * env.height, 4 * env.width
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    d = env.to_world(uv_to_direction(np.stack([u, v], -1))).reshape(-1, 3)
    solid_angle = np.sin(math.pi * v).reshape(-1) * 2 * math.pi ** 2 / (h * w)
    weights = np.maximum(d @ normals.T, 0.0) * (solid_angle / math.pi)[:, None]  # (P, K)
    return weights.T @ env.lookup(d)


@pytest.fixture(scope="module")
def exact_irradiances(clear_sky) -> dict[str, np.ndarray]:
    normals = np.array([np.array(n) / np.linalg.norm(n) for n in NORMALS.values()])
    return dict(zip(NORMALS, exact_irradiance(clear_sky.env, normals)))


@pytest.mark.parametrize("name", list(NORMALS))
def test_numpy_estimate_is_unbiased_under_a_sun(clear_sky, exact_irradiances, name):
    n = np.array(NORMALS[name]) / np.linalg.norm(NORMALS[name])
    albedo = np.array([0.8, 0.6, 0.4])
    point = ShadingPoint(n, albedo, (3, 4))
    estimates = np.array([fs_product.estimate(PixelPass(clear_sky, point, 32, (16, 64), seed, 0,
                                                        point.visibility_of_surface, (0.0, 0.0)))
                          for seed in range(160)])
    exact = albedo * exact_irradiances[name]
    standard_error = estimates.std(axis=0, ddof=1) / math.sqrt(len(estimates))
    assert np.all(np.abs(estimates.mean(axis=0) - exact) <= 4 * standard_error + 2e-3 * exact), (
        estimates.mean(axis=0), exact, standard_error)
    assert np.all(estimates.std(axis=0) < 0.2 * exact)  # and far from env's noise (0.5 to 3x)


def test_pixels_of_a_sphere_match_the_numpy_twin(gl_ctx):
    # Every normal bin the sphere's faces fall in, under the clear sky's sun: the GLSL's
    # normal bin, block, row and column choices are numpy's, so pixels agree to the float32
    # precision of directions at the sun's edge (measured: median 2e-4, at most 1.2e-3; a
    # different block moves a pixel by ~10%). A float32 tie at a bin's edge may move a rare one.
    import trimesh

    from conftest import flat_shaded
    from fsgl.renderer import Renderer
    from test_gl_render import furnace_scene
    from test_samplers_gl import twin_errors

    scene = furnace_scene(flat_shaded(trimesh.creation.icosphere(subdivisions=2)))
    scene = replace(scene, environment=Environment(path=ASSETS_DIR / "env" / "clear_sky.exr"))
    renderer = Renderer(scene, gl_ctx)
    gbuffer = renderer.gbuffer()
    covered = gbuffer.read("position")[..., 3] > 0
    normals = gbuffer.read("normal")[..., :3]
    image = renderer.render("fs-product", spp=32, seed=7, aa=1)
    renderer.release()
    rows, cols = np.nonzero(covered)
    pick = np.random.default_rng(3).choice(len(rows), 80, replace=False)
    pixels = list(zip(rows[pick], cols[pick]))
    picked = [normals[j, i].astype(np.float64) for j, i in pixels]
    unit = [n / np.linalg.norm(n) for n in picked]
    errors = twin_errors(scene, image, "fs-product", pixels, unit, (16, 64), 7, 0)
    assert len(set(normal_bin(normals[rows[pick], cols[pick]].astype(np.float64)))) > 20
    assert np.median(errors) < 1e-3
    assert np.mean(errors < 5e-3) >= 0.95


def test_product_tables_are_built_once_per_map_in_a_process():
    """cached_product_tables serves the same map's tables again, equal to a fresh build,
    and builds anew for a map that differs in one texel."""
    from fsgl.product_tables import BlockSummary, ProductTables, cached_product_tables

    radiance = np.random.default_rng(3).random((16, 32, 3)).astype(np.float32) + 0.1
    summary = BlockSummary.of(SamplingTables.build(radiance.mean(axis=2)))
    first = cached_product_tables(summary, radiance)
    assert cached_product_tables(summary, radiance.copy()) is first
    fresh = ProductTables.from_summary(summary, radiance)
    assert np.array_equal(first.packed(), fresh.packed())
    changed = radiance.copy()
    changed[3, 4, 1] += 1.0
    other_summary = BlockSummary.of(SamplingTables.build(changed.mean(axis=2)))
    assert cached_product_tables(other_summary, changed) is not first
