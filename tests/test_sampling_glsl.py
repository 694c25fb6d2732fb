"""The GLSL grid samplers and random numbers agree with their numpy twins bit for bit.

A compute shader (tests/glsl/sampling_grid.comp) runs a sampler per invocation on many
grids and records every grid_take(cell, weight) call; the chosen cells (and their order,
repeats, counts, the final rng state) must be exactly numpy's. Weights are compared to
float precision only: they involve a division, which GLSL may round differently.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np
import pytest

from fsgl.errors import FsglError
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_FREE
from fsgl.gl.shaders import IncludeFile
from fsgl.sampling import GRID_SAMPLERS, RANDOM_SAMPLERS, SAMPLERS, pcg_hash, rand01_many, sample_many, seed_for
from fsgl.shared_constants import GOLDEN_RATIO_32
from conftest import KERNELS

SIZES = [(16, 64, 32), (8, 8, 5), (4, 32, 17), (16, 64, 1), (3, 5, 2)]  # R1, R2, M


@dataclass
class GpuSelections:
    cells: list[np.ndarray]
    weights: list[np.ndarray]
    rng_states: np.ndarray


@pytest.fixture(scope="module")
def loader(gl_ctx) -> ShaderLoader:
    return ShaderLoader(gl_ctx)


_PROGRAMS: dict[tuple[str, int, int, int], moderngl.ComputeShader] = {}


def run_on_gpu(ctx: moderngl.Context, loader: ShaderLoader, name: str, grids: np.ndarray,
               spp: int, rng: np.ndarray) -> GpuSelections:
    count, r1, r2 = grids.shape
    capacity = r1 * r2 + 1  # fs/dither take a cell at most once; +1 catches an overflow
    capacity = max(capacity, spp)
    key = (name, r1, r2, capacity)  # M is the uniform pass_spp (glsl/sampling/pass_spp.glsl)
    if key not in _PROGRAMS:
        _PROGRAMS[key] = loader.compute(str(KERNELS / "sampling_grid.comp"), {
            "SAMPLER_GLSL": IncludeFile(SAMPLERS[name].glsl), "GRID_R1": r1, "GRID_R2": r2,
            "CAPACITY": capacity})
    program = _PROGRAMS[key]
    buffers = [ctx.buffer(np.ascontiguousarray(grids, np.float32).tobytes()),
               ctx.buffer(np.asarray(rng, np.uint32).tobytes()),
               ctx.buffer(reserve=4 * count * capacity),
               ctx.buffer(reserve=4 * count * capacity),
               ctx.buffer(reserve=4 * count)]
    for binding, buffer in enumerate(buffers, BINDING_FREE):  # BINDING_FREE_0, _1, ... in the kernel
        buffer.bind_to_storage_buffer(binding)
    program["grid_count"] = count
    program["pass_spp"] = spp
    program.run((count + 15) // 16)
    cells = np.frombuffer(buffers[2].read(), np.int32).reshape(count, capacity)
    weights = np.frombuffer(buffers[3].read(), np.float32).reshape(count, capacity)
    taken = np.frombuffer(buffers[4].read(), np.int32)
    states = np.frombuffer(buffers[1].read(), np.uint32).copy()
    for buffer in buffers:
        buffer.release()
    assert np.all(taken <= capacity)
    return GpuSelections([cells[g, :taken[g]] for g in range(count)],
                         [weights[g, :taken[g]] for g in range(count)], states)


def test_grids(r1: int, r2: int, random_count: int = 12) -> np.ndarray:
    """Random grids plus the adversarial ones: constant, hot cells, zero rows, all zero,
    a huge dynamic range, the importance in the last cells (they carry the remainder)."""
    rng = np.random.default_rng(r1 * 1000 + r2)
    shape = (r1, r2)
    grids = [rng.random(shape) ** 3 for _ in range(random_count)]
    grids += [rng.random(shape) * (rng.random(shape) < 0.2) for _ in range(4)]
    grids.append(np.ones(shape))
    grids.append(np.zeros(shape))
    grids.append(10.0 ** rng.uniform(-8, 8, shape))
    hot = np.zeros(shape)
    hot[r1 // 2, r2 // 3] = 3.0
    grids.append(hot)
    corner = np.zeros(shape)
    corner[-1, -1] = 1.0
    grids.append(corner)
    zero_row = rng.random(shape)
    zero_row[r1 // 2] = 0
    zero_row[:, 0] = 0
    grids.append(zero_row)
    tail = np.full(shape, 1e-3)
    tail[-1, -3:] = 1e3
    grids.append(tail)
    near_hot = np.full(shape, 1e-7)
    near_hot[0, 0] = 1e7
    grids.append(near_hot)
    return np.array(grids, dtype=np.float32)


test_grids.__test__ = False  # a helper, not a test


@pytest.mark.parametrize("r1, r2, spp", SIZES)
@pytest.mark.parametrize("name", GRID_SAMPLERS)
def test_glsl_sampler_matches_numpy(gl_ctx, loader, name, r1, r2, spp):
    grids = test_grids(r1, r2)
    states = seed_for(np.stack([np.arange(len(grids)), np.full(len(grids), 3)], -1), 17, 1)
    reference = sample_many(name, grids, spp, states if name in RANDOM_SAMPLERS else None)
    gpu = run_on_gpu(gl_ctx, loader, name, grids, spp, states)
    values = np.random.default_rng(5).random((len(grids), r1 * r2, 3))
    for g in range(len(grids)):
        ours = reference[g]
        np.testing.assert_array_equal(gpu.cells[g], ours.cells, err_msg=f"{name}, grid {g}")
        np.testing.assert_allclose(gpu.weights[g], ours.weights, rtol=2e-6, err_msg=f"{name}, grid {g}")
        gpu_estimate = (gpu.weights[g][:, None].astype(np.float64) * values[g, gpu.cells[g]]).sum(0)
        np.testing.assert_allclose(gpu_estimate, ours.estimate(values[g]), rtol=2e-6)
    if name in RANDOM_SAMPLERS:
        np.testing.assert_array_equal(gpu.rng_states, reference.rng_states)


def test_glsl_random_numbers_match_numpy(gl_ctx, loader):
    draws = 8
    words = np.concatenate([np.arange(64), [2**31, 2**32 - 1, 0x9E3779B9],
                            np.random.default_rng(0).integers(0, 2**32, 61)]).astype(np.uint32)
    program = loader.compute(str(KERNELS / "sampling_random.comp"), {"DRAWS": draws})
    buffers = [gl_ctx.buffer(words.tobytes())] + [gl_ctx.buffer(reserve=4 * words.size * k)
                                                   for k in (1, 1, draws)]
    for binding, buffer in enumerate(buffers, BINDING_FREE):  # BINDING_FREE_0, _1, ... in the kernel
        buffer.bind_to_storage_buffer(binding)
    program["word_count"] = words.size
    program.run((words.size + 63) // 64)
    hashes, seeds = (np.frombuffer(b.read(), np.uint32) for b in buffers[1:3])
    values = np.frombuffer(buffers[3].read(), np.float32).reshape(words.size, draws)
    np.testing.assert_array_equal(hashes, pcg_hash(words))
    pixels = np.stack([words, words ^ np.uint32(GOLDEN_RATIO_32)], -1)
    np.testing.assert_array_equal(seeds, seed_for(pixels, words * np.uint32(7), words % 3))
    np.testing.assert_array_equal(values, rand01_many(words, draws)[0])  # bit for bit
    for buffer in buffers:
        buffer.release()


def test_missing_grid_defines_are_a_clear_error(loader):
    with pytest.raises(FsglError, match="GRID_R1 and GRID_R2"):
        loader.compute(str(KERNELS / "sampling_grid.comp"),
                       {"SAMPLER_GLSL": IncludeFile(SAMPLERS["fs"].glsl), "GRID_R1": 4, "CAPACITY": 4})


def test_an_include_by_define_needs_its_file(loader):
    with pytest.raises(FsglError, match="SAMPLER_GLSL: the program's defines name no file"):
        loader.compute(str(KERNELS / "sampling_grid.comp"), {"GRID_R1": 4, "GRID_R2": 4})
