"""Environment maps in numpy: the docs/conventions.md convention, validation, sampling tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fsgl.envmap import EnvironmentMap, SamplingTables, bilinear_uv, luminance, validate_radiance
from fsgl.errors import FsglError
from fsgl.image_io import read_image, write_image
from fsgl.scene import Environment


def direction(u: float, v: float) -> np.ndarray:
    phi, theta = 2 * math.pi * u, math.pi * v
    return np.array([math.sin(phi) * math.sin(theta), math.cos(theta), -math.cos(phi) * math.sin(theta)])


def indexed_map(h: int = 8, w: int = 16) -> EnvironmentMap:
    rgb = np.zeros((h, w, 3), np.float32)
    rgb[..., 0] = np.arange(w)[None, :]
    rgb[..., 1] = np.arange(h)[:, None]
    rgb[..., 2] = 1.0
    return EnvironmentMap(rgb)


def test_lookup_hits_texel_centres_like_mitsuba():
    env = indexed_map()
    # Column c's centre is at u = (c + 0.5)/W; row r at v = r/(H-1) (Mitsuba 3 envmap).
    for c, r in [(0, 1), (3, 2), (15, 6), (8, 4)]:  # not the poles, where u is undefined
        value = env.lookup(direction((c + 0.5) / 16, r / 7))
        np.testing.assert_allclose(value, [c, r, 1], atol=1e-4)
    # u = 0 lies between the last and the first column: the lookup wraps.
    np.testing.assert_allclose(env.lookup(direction(0.0, 3 / 7))[0], 7.5, atol=1e-4)


def test_zenith_is_row_zero_and_minus_z_is_u_zero():
    env = indexed_map()
    assert env.lookup(np.array([0.0, 1.0, 0.0]))[1] == pytest.approx(0.0)
    assert env.lookup(np.array([0.0, -1.0, 0.0]))[1] == pytest.approx(7.0)
    # -Z is u = 0, +X is u = 1/4 (atan2(x, -z)).
    assert env.lookup(np.array([1.0, 0.0, 0.0]))[0] == pytest.approx(16 * 0.25 - 0.5, abs=1e-4)


def test_rotation_matches_mitsuba_to_world_rotate_y():
    env = indexed_map()
    rotated = EnvironmentMap(env.radiance, rotation_deg=90.0)
    # to_world = R_y(90) maps local -Z onto world -X: looking along -X sees column u = 0.
    np.testing.assert_allclose(rotated.lookup(np.array([-1.0, 0.0, 0.0])),
                               env.lookup(np.array([0.0, 0.0, -1.0])), atol=1e-4)


def test_constant_environment():
    env = EnvironmentMap.load(Environment(constant=(0.5, 1.0, 2.0), scale=2.0))
    np.testing.assert_allclose(env.lookup(np.random.default_rng(0).normal(size=(50, 3))), [[1, 2, 4]] * 50)


def test_validation_repairs_nan_and_negative_and_rejects_bad_shapes():
    pixels = np.ones((4, 8, 3), np.float32)
    pixels[0, 0, 0] = np.nan
    pixels[1, 1, 1] = -0.001
    pixels[2, 2, 2] = np.inf
    with pytest.warns(UserWarning):
        fixed = validate_radiance(pixels, "m.exr")
    assert np.isfinite(fixed).all() and fixed.min() == 0.0
    with pytest.raises(FsglError, match="twice as wide"):
        validate_radiance(np.ones((4, 4, 3), np.float32), "m.exr")
    gray = validate_radiance(np.full((4, 8, 1), 3.0, np.float32), "g.exr")
    assert gray.shape == (4, 8, 3) and (gray == 3.0).all()


def test_exr_round_trip_and_missing_file(tmp_path):
    rgb = np.random.default_rng(1).random((8, 16, 3)).astype(np.float32) * 100
    write_image(tmp_path / "m.exr", rgb)
    np.testing.assert_array_equal(read_image(tmp_path / "m.exr"), rgb)
    with pytest.raises(FsglError, match="not found"):
        EnvironmentMap.load(Environment(path=tmp_path / "none.exr"))
    (tmp_path / "junk.exr").write_bytes(b"not an image at all")
    with pytest.raises(FsglError, match="cannot read image"):
        EnvironmentMap.load(Environment(path=tmp_path / "junk.exr"))


def test_sampling_tables_are_a_density_that_follows_the_interpolated_map():
    rgb = np.random.default_rng(2).random((16, 32, 3)).astype(np.float32) ** 8
    env = EnvironmentMap(rgb)
    tables = SamplingTables.build(env.sampling_weights())
    assert tables.marginal_cdf[0] == 0 and tables.marginal_cdf[-1] == 1
    assert np.all(np.diff(tables.marginal_cdf) >= 0) and np.all(np.diff(tables.conditional_cdf, axis=1) >= 0)
    u, v = np.meshgrid((np.arange(640) + 0.5) / 640, (np.arange(600) + 0.5) / 600)
    pdf = tables.pdf_uv(np.stack([u, v], axis=-1))
    assert pdf.mean() == pytest.approx(1.0, rel=2e-3)  # integrates to 1 over [0,1]^2
    # Positive wherever the bilinear radiance is; luminance x sin θ at the texels,
    # interpolated as the radiance is (the pole rows weigh half a row's sin θ, not 0).
    radiance = env.lookup_uv(u, v)
    assert np.all(pdf[radiance.sum(axis=-1) > 0] > 0)
    theta = np.pi * np.arange(16) / 15
    nodes = luminance(rgb) * np.maximum(np.sin(theta), np.sin(np.pi / 30))[:, None]
    ratio = pdf / bilinear_uv(nodes, u, v)
    np.testing.assert_allclose(ratio, ratio.mean(), rtol=1e-4)
    # A uniform map: the density is sin θ interpolated between rows: ∝ sin θ within 1 %, and
    # within 2 % of (π/2)·sin θ, the density exactly ∝ sin θ (chords, and the pole rows' floor).
    flat = SamplingTables.build(EnvironmentMap(np.ones((16, 32, 3), np.float32)).sampling_weights())
    inner = (v > 1 / 15) & (v < 14 / 15)
    ratio = flat.pdf_uv(np.stack([u, v], axis=-1))[inner] / np.sin(np.pi * v[inner])
    assert ratio.std() / ratio.mean() < 0.01 and ratio.mean() == pytest.approx(np.pi / 2, rel=0.02)


def test_sampled_points_follow_their_density(rng):
    rgb = np.random.default_rng(3).random((8, 16, 3)).astype(np.float32) ** 6
    tables = SamplingTables.build(EnvironmentMap(rgb).sampling_weights())
    uv, pdf = tables.sample_uv(rng.random((400_000, 2)))
    np.testing.assert_allclose(pdf, tables.pdf_uv(uv), rtol=1e-4, atol=1e-6)  # its own density, exactly
    # Histogram over a 32 x 14 grid of bins against the density's integral over each bin.
    counts, _, _ = np.histogram2d(uv[:, 1], uv[:, 0], bins=(14, 32), range=((0, 1), (0, 1)))
    fu, fv = np.meshgrid((np.arange(32 * 8) + 0.5) / (32 * 8), (np.arange(14 * 8) + 0.5) / (14 * 8))
    expected = tables.pdf_uv(np.stack([fu, fv], -1)).reshape(14, 8, 32, 8).mean(axis=(1, 3)) / (14 * 32)
    expected *= len(uv)
    z = (counts - expected) / np.sqrt(expected + 1)
    assert np.abs(z).max() < 5.5, np.abs(z).max()


def test_hdr_files_load_like_exr(tmp_path):
    rgb = (np.random.default_rng(4).random((8, 16, 3)) * 50).astype(np.float32)
    write_image(tmp_path / "m.hdr", rgb)
    loaded = EnvironmentMap.load(Environment(path=tmp_path / "m.hdr")).radiance
    # RGBE: 8-bit mantissas sharing the largest channel's exponent.
    assert np.all(np.abs(loaded - rgb) <= rgb.max(axis=-1, keepdims=True) / 128)
