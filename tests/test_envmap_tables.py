"""Sampling tables built in bands of rows, and the environment upload in bands.

The banded build must give exactly the float32 tables of the whole-map float64 build it
replaced (the goldens of env, mis, reference and fs-mis depend on them), which is kept
here as the oracle; and building plus uploading a map must hold little more host memory
than its float32 tables.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from fsgl.envmap import EnvironmentMap, SamplingTables, luminance
from fsgl.passes.lighting import EnvironmentTextures, rgba_texture
from fsgl.resources import ASSETS_DIR
from fsgl.scene import Environment
from fsgl.gl.texel_textures import never_power_of_two

BAND_ROWS = (1, 2, 3, 7, None)  # None: the default, about TABLE_BAND_TEXELS texels a band


def whole_map_tables(radiance: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The oracle: sampling_weights and SamplingTables.build as they were before banding,
    on whole-map float64 arrays; (marginal, conditional, node_pdf) float32."""
    h = radiance.shape[0]
    theta = np.arange(h) * (math.pi / (h - 1))
    sin_theta = np.maximum(np.sin(theta), math.sin(0.5 * math.pi / (h - 1)))
    weights = luminance(radiance).astype(np.float64) * sin_theta[:, None]
    h, w = weights.shape
    if not weights.sum() > 0:
        weights = np.ones((h, w))
    rows = weights[:-1] + weights[1:]
    cells = 0.25 * (rows + np.roll(rows, -1, axis=1))
    row_sums = cells.sum(axis=1)
    total = row_sums.sum()
    conditional = np.zeros((h - 1, w + 1))
    conditional[:, 1:] = np.cumsum(cells, axis=1) / np.maximum(row_sums, 1e-300)[:, None]
    conditional[row_sums <= 0, 1:] = np.arange(1, w + 1) / w
    conditional[:, -1] = 1.0
    marginal = np.concatenate([[0.0], np.cumsum(row_sums) / total])
    marginal[-1] = 1.0
    node_pdf = weights * (w * (h - 1) / total)
    return marginal.astype(np.float32), conditional.astype(np.float32), node_pdf.astype(np.float32)


def assert_tables_equal(tables: SamplingTables, expected: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    for name, got, want in zip(("marginal", "conditional", "node_pdf"),
                               (tables.marginal_cdf, tables.conditional_cdf, tables.node_pdf), expected):
        assert got.dtype == np.float32 and got.flags.c_contiguous, name
        assert np.array_equal(got, want), f"{name}: {np.count_nonzero(got != want)} entries differ"


def synthetic_maps() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(11)
    maps = {f"random {h}x{2 * h}": rng.random((h, 2 * h, 3), dtype=np.float32) ** 8 for h in (2, 3, 5, 8, 37)}
    maps["black 9x18"] = np.zeros((9, 18, 3), np.float32)
    zero_rows = rng.random((23, 46, 3), dtype=np.float32) * 1e3
    zero_rows[[0, 1, 6, 7, 8, 15, 21, 22]] = 0  # unreachable cell rows at both poles and across band edges
    maps["zero rows 23x46"] = zero_rows
    sun = np.full((16, 32, 3), 0.01, np.float32)
    sun[4, 9] = 1e9  # one texel dominating the total
    maps["sun 16x32"] = sun
    return maps


@pytest.mark.parametrize("name, radiance", synthetic_maps().items(), ids=list(synthetic_maps()))
def test_banded_tables_equal_the_whole_map_build_bit_for_bit(name, radiance):
    expected = whole_map_tables(radiance)
    envmap = EnvironmentMap(radiance)
    for band_rows in BAND_ROWS:
        assert_tables_equal(SamplingTables.of(envmap, band_rows), expected)
    assert_tables_equal(SamplingTables.build(envmap.sampling_weights(), band_rows=2), expected)


@pytest.mark.filterwarnings("ignore:.*texels are negative")  # lossy EXR compression in two of them
@pytest.mark.parametrize("map_name", ["clear_sky", "interior", "night", "overcast"])
def test_banded_tables_of_the_shipped_maps_equal_the_whole_map_build(map_name):
    envmap = EnvironmentMap.load(Environment(path=ASSETS_DIR / "env" / f"{map_name}.exr"))
    expected = whole_map_tables(envmap.radiance)
    for band_rows in (5, 64, None):  # 5 rows: 103 bands of a 512-row map, the last of 1 cell row
        assert_tables_equal(SamplingTables.of(envmap, band_rows), expected)


def test_sampling_weights_of_a_band_are_the_whole_maps_rows():
    envmap = EnvironmentMap(np.random.default_rng(5).random((13, 26, 3), dtype=np.float32))
    whole = envmap.sampling_weights()
    for first, last in ((0, 13), (0, 1), (4, 9), (12, 13)):
        assert np.array_equal(envmap.sampling_weights(first, last), whole[first:last])


def test_the_textures_hold_the_map_and_its_tables(gl_ctx):
    rng = np.random.default_rng(6)
    rgb, alpha = rng.random((7, 14, 3), dtype=np.float32), rng.random((7, 14), dtype=np.float32)
    for band_rows in (1, 3, 7, None):  # 3: bands of 3, 3 and 1 rows
        texture = rgba_texture(gl_ctx, rgb, alpha, band_rows)  # texel (r, c) at r W + c, not padded
        texels = np.frombuffer(texture.buffer.read(), np.float32).reshape(7, 14, 4)
        texture.release()
        assert np.array_equal(texels, np.concatenate([rgb, alpha[..., None]], axis=2)), band_rows
    envmap = EnvironmentMap(rng.random((8, 16, 3), dtype=np.float32))
    textures = EnvironmentTextures(gl_ctx, envmap)
    tables = SamplingTables.of(envmap)
    try:
        for texture, table in zip(textures.tables.values(), (tables.marginal_cdf, tables.conditional_cdf)):
            # entry i at texel i of the buffer texture (its count padded past a power of two)
            texels = np.frombuffer(texture.buffer.read(), np.float32)
            assert texture.texels == never_power_of_two(table.size) == texels.size
            assert np.array_equal(texels[:table.size], table.ravel())
        texels = np.frombuffer(textures.texture.buffer.read(), np.float32).reshape(8, 16, 4)
        assert np.array_equal(texels[..., 3], tables.node_pdf) and np.array_equal(texels[..., :3], envmap.radiance)
    finally:
        textures.release()


def test_building_and_uploading_a_map_needs_less_host_memory_than_the_map(gl_ctx):
    """4096x2048 (96 MiB of radiance): the float32 tables are 2/3 of the radiance's bytes,
    the bands add ~16 MiB; the whole-map float64 build and RGBA copies took 4x the radiance."""
    radiance = np.random.default_rng(7).random((2048, 4096, 3), dtype=np.float32)
    envmap = EnvironmentMap(radiance)
    tracemalloc.start()
    try:
        textures = EnvironmentTextures(gl_ctx, envmap)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    textures.release()
    assert peak < 1.0 * radiance.nbytes, f"peak {peak / 2**20:.0f} MiB beyond the {radiance.nbytes / 2**20:.0f} MiB map"
