"""The numpy grid samplers (fsgl.sampling): counts, exactness, stratification, unbiasedness.

See docs/sampling.md for the findings these tests pin down (fs's sample count, the
serpentine variant's stratification).
"""

from __future__ import annotations

import warnings
from fractions import Fraction

import numpy as np
import pytest

from fsgl.errors import FsglError
from fsgl.sampling import (GRID_SAMPLERS, RANDOM_SAMPLERS, STREAM_DITHER, STREAM_RESAMPLE,
                           cell_centres, dither_many, estimate, fs_many, pcg_hash, rand01, rand01_many,
                           resample_many, sample, sample_many, seed_for)
from fsgl.sampling.fs import fs
from fsgl.sampling.fs_serpentine import fs_serpentine
from fsgl.sampling.kernel import schedule


def smooth_importance(u: np.ndarray) -> np.ndarray:
    """A smooth positive importance on [0,1)^D (D = u.shape[-1])."""
    wave = np.prod(np.cos(2 * np.pi * u + np.arange(u.shape[-1])), axis=-1)
    return np.exp(0.8 * wave) + 0.2


def smooth_factor(u: np.ndarray) -> np.ndarray:
    """A smooth factor that F has besides I (think: visibility, colour)."""
    return 1.0 + 0.5 * np.cos(np.pi * u[..., 0]) * np.sin(2 * np.pi * u[..., -1])


def random_smooth_grids(rng: np.random.Generator, count: int, shape: tuple[int, int],
                        amplitude: float = 0.5) -> np.ndarray:
    """exp of random low-frequency cosines: environment-like importance grids."""
    u = cell_centres(shape)
    out = np.zeros((count,) + shape)
    for _ in range(6):
        freq = rng.integers(0, 3, (count, 1, 1, 2))
        phase = rng.random((count, 1, 1, 2)) * 2 * np.pi
        amp = amplitude * rng.normal(size=(count, 1, 1))
        out += amp * np.prod(np.cos(2 * np.pi * freq * u + phase), axis=-1)
    return np.exp(out).astype(np.float32)


def sampler_rng(name: str, count: int = 1, seed: int = 7):
    if name not in RANDOM_SAMPLERS:
        return None
    return seed_for(np.stack([np.arange(count), np.zeros(count, int)], -1), seed, STREAM_DITHER)


def fs_exact(grid: np.ndarray, spp: int) -> tuple[int, Fraction]:
    """fs in exact rational arithmetic: (count K, last cell's remainder / I_T)."""
    flat = [Fraction(float(x)) for x in grid.reshape(-1)]
    threshold = sum(flat) / spp
    acc = list(flat)
    count = 0
    for step in schedule(grid.shape):
        rem = acc[step.cell]
        if flat[step.cell] > 0 and rem > threshold:
            rem -= threshold
            count += 1
        for target, weight in zip(step.targets, step.weights):
            acc[target] += rem * Fraction(float(weight))
    return count, rem / threshold


# -- random numbers ---------------------------------------------------------------------------

def reference_pcg_hash(v: int) -> int:
    """Jarzynski & Olano's pcg hash in plain Python integers."""
    state = (v * 747796405 + 2891336453) % 2**32
    word = (((state >> ((state >> 28) + 4)) ^ state) * 277803737) % 2**32
    return (word >> 22) ^ word


def test_pcg_hash_matches_a_plain_integer_reference():
    words = [0, 1, 2, 12345, 2**31, 2**32 - 1]
    assert pcg_hash(words).tolist() == [reference_pcg_hash(v) for v in words]
    assert pcg_hash(5).shape == () and int(pcg_hash(5)) == reference_pcg_hash(5)


def test_rand01_stream_jump_ahead_equals_stepping():
    states = np.array([0, 1, 99, 2**32 - 1], dtype=np.uint32)
    jumped, end = rand01_many(states, 50)
    stepped, state = [], states
    for _ in range(50):
        value, state = rand01(state)
        stepped.append(value)
    np.testing.assert_array_equal(jumped, np.stack(stepped, axis=-1))
    np.testing.assert_array_equal(end, state)
    assert jumped.dtype == np.float32 and jumped.min() >= 0 and jumped.max() < 1
    # the first draw of a stream seeded with s is pcg_hash(s)'s top 24 bits
    np.testing.assert_array_equal(jumped[:, 0], (pcg_hash(states) >> 8) / np.float32(2**24))


def test_seed_for_separates_pixels_seeds_and_streams():
    pixels = np.stack(np.meshgrid(np.arange(32), np.arange(32)), -1).reshape(-1, 2)
    seeds = [seed_for(pixels, s, st) for s in (0, 1) for st in (STREAM_DITHER, STREAM_RESAMPLE)]
    assert all(np.unique(s).size == len(pixels) for s in seeds)
    assert np.unique(np.concatenate(seeds)).size == 4 * len(pixels)
    np.testing.assert_array_equal(seed_for(pixels, 1, STREAM_DITHER), seeds[2])
    values, _ = rand01_many(seeds[0], 16)
    assert abs(values.mean() - 0.5) < 0.01  # 16384 draws: sigma ~ 0.0023


# -- common interface ----------------------------------------------------------------------------

def test_cell_centres():
    c = cell_centres((2, 4))
    assert c.shape == (2, 4, 2)
    np.testing.assert_allclose(c[1, 3], [0.75, 0.875])
    np.testing.assert_allclose(c[0, 0], [0.25, 0.125])


@pytest.mark.parametrize("name", GRID_SAMPLERS)
def test_estimate_handles_vector_values_flat_values_and_batches(name, rng):
    grids = rng.random((3, 4, 8)).astype(np.float32) + 0.1
    values = rng.random((3, 4, 8, 3))
    batch = sample_many(name, grids, 5, sampler_rng(name, 3))
    per_grid = np.array([estimate(batch[g], values[g]) for g in range(3)])
    assert per_grid.shape == (3, 3)
    np.testing.assert_allclose(batch.estimate(values), per_grid)
    np.testing.assert_allclose(batch.estimate(values.reshape(3, 32, 3)), per_grid)
    np.testing.assert_allclose(estimate(batch[1], values[1].reshape(32, 3)), per_grid[1])
    assert isinstance(estimate(batch[0], values[0, ..., 0]), float)


@pytest.mark.parametrize("name", GRID_SAMPLERS)
def test_all_zero_grid_chooses_nothing_and_estimates_zero(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division-by-zero or NaN warnings either
        sel = sample(name, np.zeros((4, 8)), 5, 3 if name in RANDOM_SAMPLERS else None)
        assert sel.count == 0
        assert estimate(sel, np.ones((4, 8, 3))).tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("name", GRID_SAMPLERS)
def test_zero_cells_are_never_chosen_and_weights_are_finite(name, rng):
    grids = rng.random((20, 8, 16)).astype(np.float32) * (rng.random((20, 8, 16)) < 0.3)
    grids[0] = 0
    grids[1, 3] = 0  # a zero row
    grids[2, :, :] = 0
    grids[2, 0, 0] = 1  # one hot cell
    batch = sample_many(name, grids, 17, sampler_rng(name, 20))
    assert np.all(grids.reshape(20, -1)[np.repeat(np.arange(20), batch.counts), batch.cells] > 0)
    assert np.all(np.isfinite(batch.weights)) and np.all(batch.weights > 0)


def test_bad_input_is_rejected():
    with pytest.raises(FsglError, match=">= 0"):
        fs(np.array([[1.0, -1.0]]), 2)
    with pytest.raises(FsglError, match="finite"):
        fs(np.array([[1.0, np.nan]]), 2)
    with pytest.raises(FsglError, match="positive integer"):
        fs(np.ones((2, 2)), 0)
    with pytest.raises(FsglError, match="unknown grid sampler"):
        sample("nope", np.ones((2, 2)), 2)
    with pytest.raises(FsglError, match="rng"):
        sample("dither", np.ones((2, 2)), 2)
    with pytest.raises(FsglError, match="2D"):
        fs_serpentine(np.ones((2, 2, 2)), 2)


# -- furnace: estimate exact when F is proportional to I -----------------------------------

def adversarial_grids(shape: tuple[int, int]) -> np.ndarray:
    rng = np.random.default_rng(99)
    grids = [np.ones(shape), rng.random(shape), 10.0 ** rng.uniform(-8, 8, shape)]
    hot = np.zeros(shape)
    hot[shape[0] // 2, shape[1] // 3] = 5.0
    last = np.full(shape, 1e-3)
    last[-1, -2:] = 1e3  # the importance sits in the last cells: they carry the remainder
    only_last = np.zeros(shape)
    only_last[-1, -1] = 1.0
    near_hot = np.full(shape, 1e-6)
    near_hot[0, 0] = 1e6
    return np.array(grids + [hot, last, only_last, near_hot], dtype=np.float32)


@pytest.mark.parametrize("name", ["fs", "fs-serpentine", "resample"])
def test_furnace_estimate_is_exact_whatever_the_count(name):
    """F = c*I: every sample contributes c*S/(N*K) (fs*) or c*S/(N*M) (resample)."""
    grids = adversarial_grids((8, 16))
    values = 2.5 * grids.astype(np.float64)
    batch = sample_many(name, grids, 17, sampler_rng(name, len(grids)))
    np.testing.assert_allclose(batch.estimate(values), values.mean(axis=(1, 2)), rtol=2e-6)


def test_dither_furnace_is_exact_only_on_average():
    """Dithering weights 1/(N p) (unbiased, as the paper's baseline), not S/(N K)."""
    grid = np.ones((8, 16), np.float32)
    batch = dither_many(np.broadcast_to(grid, (1000, 8, 16)), 17, np.arange(1000))
    estimates = batch.estimate(np.broadcast_to(grid, (1000, 8, 16)))
    np.testing.assert_allclose(estimates, batch.counts / 17)  # each sample: 1/M
    assert abs(estimates.mean() - 1) < 4 * estimates.std() / np.sqrt(1000)


# -- fs: sample count (docs/sampling.md) ----------------------------------------------------

@pytest.mark.parametrize("shape, spp", [((64,), 9), ((8, 16), 17), ((16, 64), 32), ((4, 4, 6), 11)])
def test_fs_takes_m_or_slightly_fewer_on_smooth_grids(shape, spp):
    u = cell_centres(shape)
    grid = smooth_importance(u).astype(np.float32)
    sel = fs(grid, spp)
    deficit = spp - sel.count
    assert 0 <= deficit <= (1 if len(shape) <= 2 else 2)
    np.testing.assert_allclose(estimate(sel, grid), grid.astype(np.float64).mean(), rtol=1e-6)


def test_fs_in_exact_arithmetic_ends_one_short():
    """With "greater than" and exact sums the last cell is left holding exactly I_T."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        count, last_remainder = fs_exact(rng.random((4, 8)).astype(np.float32), 5)
        assert (count, last_remainder) == (4, 1)


def test_fs_count_in_float_is_m_or_m_minus_one_on_random_grids(rng):
    grids = rng.random((300, 8, 16)).astype(np.float32) ** 2
    counts = fs_many(grids, 17).counts
    assert set(np.unique(counts)) == {16, 17}  # float rounding decides the last sample


def test_fs_count_can_fall_far_below_m():
    """One sample per cell at most: importance that reaches the end unspent is lost."""
    grid = np.zeros((4, 8), np.float32)
    grid[-1, -1] = 1.0
    assert fs(grid, 32).count == 1
    assert fs_serpentine(grid, 32).count == 1


def test_fs_serpentine_takes_exactly_m_on_positive_grids(rng):
    grids = random_smooth_grids(rng, 200, (16, 64))
    assert np.all(sample_many("fs-serpentine", grids, 32).counts == 32)


def test_fs_does_not_depend_on_how_the_batch_is_shaped(rng):
    grids = rng.random((2, 3, 4, 8)).astype(np.float32)
    batch = fs_many(grids, 7, grid_ndim=2)
    assert len(batch) == 6
    np.testing.assert_array_equal(batch[4].cells, fs(grids[1, 1], 7).cells)
    np.testing.assert_array_equal(batch[4].weights, fs(grids[1, 1], 7).weights)


# -- stratification ---------------------------------------------------------------------

def test_fs_in_1d_is_systematic_sampling(rng):
    """In 1D the scan is exact systematic sampling: any run of cells gets its share +-1."""
    grid = (rng.random(400) + 0.5).astype(np.float32)
    sel = fs(grid, 40)
    taken = np.zeros(400)
    taken[sel.cells] = 1
    expected = np.cumsum(grid) / grid.sum() * 40
    run_error = np.cumsum(taken) - expected
    assert np.ptp(run_error) <= 1.0 + 1e-4


def block_counts(batch, shape: tuple[int, int], block: tuple[int, int]) -> np.ndarray:
    taken = np.zeros((len(batch), shape[0] * shape[1]))
    np.add.at(taken, (np.repeat(np.arange(len(batch)), batch.counts), batch.cells), 1)
    r, c = shape[0] // block[0], shape[1] // block[1]
    return taken.reshape(len(batch), r, block[0], c, block[1]).sum(axis=(2, 4))


def test_serpentine_stratifies_along_the_scan_rows_better_than_resampling(rng):
    """Counts in bands of columns (all rows, 8 columns): error diffusion spreads the
    samples evenly along the scan's fast axis u2."""
    shape = (16, 64)
    grids = random_smooth_grids(rng, 100, shape, amplitude=0.3)
    share = grids / grids.sum(axis=(1, 2), keepdims=True) * 32
    expected = share.reshape(100, 1, 16, 8, 8).sum(axis=(2, 4))

    def spread(name: str) -> float:
        batch = sample_many(name, grids, 32, sampler_rng(name, 100))
        return float(np.sqrt(np.mean((block_counts(batch, shape, (16, 8)) - expected) ** 2)))

    assert spread("fs-serpentine") < 0.5 * spread("resample")


def mean_lag_in_rows(name: str, grids: np.ndarray, spp: int) -> float:
    """How far below (in rows of u1) the samples' mean lies from the importance's mean."""
    rows = np.arange(grids.shape[1], dtype=np.float64)[:, None]
    batch = sample_many(name, grids, spp, sampler_rng(name, len(grids)))
    grid_of = np.repeat(np.arange(len(grids)), batch.counts)
    sample_row = np.bincount(grid_of, batch.cells // grids.shape[2]) / batch.counts
    importance_row = (grids * rows).sum(axis=(1, 2)) / grids.sum(axis=(1, 2))
    return float(np.mean(sample_row - importance_row))


def test_diffusion_samples_lag_behind_the_importance_at_low_density(rng):
    """A documented weakness (docs/sampling.md): the remainder in flight is carried down
    and right, so at M/N = 1/32 the samples sit rows below their importance; the I_T/2
    rule of the serpentine variant carries less, and a higher density shrinks the lag."""
    grids = random_smooth_grids(rng, 50, (16, 64), amplitude=0.3)
    lag_fs, lag_serpentine = mean_lag_in_rows("fs", grids, 32), mean_lag_in_rows("fs-serpentine", grids, 32)
    assert lag_fs > 3 and 0.5 < lag_serpentine < lag_fs
    assert mean_lag_in_rows("fs", grids, 128) < lag_fs / 2
    assert abs(mean_lag_in_rows("resample", grids, 32)) < 0.5


def relative_error(name: str, grids: np.ndarray, spp: int, factor: np.ndarray) -> float:
    """RMS relative error of the estimate of (1/N) sum I*factor over a batch of grids."""
    values = grids * factor
    batch = sample_many(name, grids, spp, sampler_rng(name, len(grids)))
    return float(np.sqrt(np.mean((batch.estimate(values) / values.mean(axis=(1, 2)) - 1) ** 2)))


def test_diffusion_beats_resampling_at_moderate_density(rng):
    shape = (16, 64)
    grids = random_smooth_grids(rng, 100, shape)
    factor = smooth_factor(cell_centres(shape))
    resampled = relative_error("resample", grids, 128, factor)
    assert relative_error("fs", grids, 128, factor) < 0.8 * resampled
    assert relative_error("fs-serpentine", grids, 128, factor) < 0.6 * resampled
    # at the default density 32/1024 only the serpentine variant beats resampling
    assert relative_error("fs-serpentine", grids, 32, factor) < relative_error("resample", grids, 32, factor)


# -- convergence --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["fs", "fs-serpentine"])
def test_error_falls_as_the_grid_and_m_grow(name):
    fine = cell_centres((256, 256))
    exact = float(np.mean(smooth_importance(fine) * smooth_factor(fine)))
    errors = []
    for shape, spp in [((4, 16), 8), ((8, 32), 32), ((16, 64), 128), ((32, 128), 512)]:
        u = cell_centres(shape)
        grid = smooth_importance(u).astype(np.float32)
        sel = sample(name, grid, spp)
        errors.append(abs(estimate(sel, grid * smooth_factor(u)) / exact - 1))
    assert errors[-1] < errors[0] / 10 and errors[-1] < errors[1]


def test_fs_error_falls_as_m_grows_on_a_fixed_grid():
    u = cell_centres((16, 64))
    grid = smooth_importance(u).astype(np.float32)
    values = grid * smooth_factor(u)
    errors = [abs(estimate(fs(grid, m), values) / values.mean() - 1) for m in (8, 32, 128, 512)]
    assert errors[-1] < errors[0] / 10 and errors[-1] < errors[1]


# -- random samplers: unbiased, reproducible ----------------------------------------------------

@pytest.mark.parametrize("many", [dither_many, resample_many])
def test_random_samplers_are_unbiased(many, rng):
    grid = (rng.random((8, 8)) ** 3 + 0.01).astype(np.float32)
    values = grid * smooth_factor(cell_centres((8, 8)))
    trials = 4000
    states = seed_for(np.stack([np.arange(trials), np.ones(trials, int)], -1), 11, STREAM_RESAMPLE)
    estimates = many(np.broadcast_to(grid, (trials, 8, 8)), 5, states).estimate(
        np.broadcast_to(values, (trials, 8, 8)))
    standard_error = estimates.std() / np.sqrt(trials)
    assert abs(estimates.mean() - values.mean()) < 4 * standard_error


def test_dither_count_has_the_right_mean(rng):
    grid = (rng.random((8, 8)) + 0.1).astype(np.float32)
    p = np.minimum(1, 5 * grid / grid.sum())
    counts = dither_many(np.broadcast_to(grid, (2000, 8, 8)), 5, np.arange(2000)).counts
    assert abs(counts.mean() - p.sum()) < 4 * np.sqrt((p * (1 - p)).sum() / 2000)


@pytest.mark.parametrize("name", sorted(RANDOM_SAMPLERS & set(GRID_SAMPLERS)))
def test_random_samplers_are_reproducible_and_advance_their_stream(name, rng):
    grid = rng.random((8, 16)).astype(np.float32)
    a, b, c = (sample(name, grid, 17, seed) for seed in (5, 5, 6))
    np.testing.assert_array_equal(a.cells, b.cells)
    np.testing.assert_array_equal(a.weights, b.weights)
    assert not np.array_equal(a.cells, c.cells)
    draws = 128 if name == "dither" else 17  # one per cell, or one per sample
    assert a.rng_state == int(rand01_many(np.uint32(5), draws)[1])


def test_resample_draws_m_times_with_weights_b_over_m_i(rng):
    grid = rng.random((4, 32)).astype(np.float32)
    sel = sample("resample", grid, 17, 42)
    assert sel.count == 17
    np.testing.assert_allclose(sel.weights, grid.sum() / (128 * 17 * grid.reshape(-1)[sel.cells]),
                               rtol=1e-6)


@pytest.mark.parametrize("name", ["fs", "fs-serpentine"])
def test_m_of_one_still_takes_a_sample_and_stays_exact(name):
    """With M = 1 the accumulator reaches I_T at best, so the paper's "greater than" never
    fires; the scan then takes its fullest cell (fs.py), and F ∝ I stays exact."""
    grids = adversarial_grids((8, 16))
    batch = sample_many(name, grids, 1)
    assert np.all(batch.counts == 1)
    values = 3.0 * grids.astype(np.float64)
    np.testing.assert_allclose(batch.estimate(values), values.mean(axis=(1, 2)), rtol=2e-6)
