#version 430
// Test harness for the grid samplers (tests/test_sampling_glsl.py): one invocation runs
// the sampler chosen by the uniform `sampler_id` (0 fs, 1 fs-serpentine, 2 dither,
// 3 resample; a uniform, so one compile serves all four) on one grid and records every
// grid_take(cell, weight) call, the call count and the final rng state.
// Defines: GRID_R1, GRID_R2, SPP, CAPACITY (records kept per grid).

layout(local_size_x = 16) in;

layout(std430, binding = 0) readonly buffer Grids { float grids[]; };
layout(std430, binding = 1) buffer Rng { uint rng_states[]; };
layout(std430, binding = 2) writeonly buffer Cells { int out_cells[]; };
layout(std430, binding = 3) writeonly buffer Weights { float out_weights[]; };
layout(std430, binding = 4) writeonly buffer Counts { int out_counts[]; };

uniform int grid_count;
uniform int sampler_id;

int g_base;
int g_taken;

#include "sampling/fs.glsl"
#include "sampling/fs_serpentine.glsl"
#include "sampling/dither.glsl"
#include "sampling/resample.glsl"

void grid_take(int cell, float weight) {
    if (g_taken < CAPACITY) {
        out_cells[g_base + g_taken] = cell;
        out_weights[g_base + g_taken] = weight;
    }
    ++g_taken;
}

void main() {
    int g = int(gl_GlobalInvocationID.x);
    if (g >= grid_count) {
        return;
    }
    for (int i = 0; i < GRID_N; ++i) {
        grid_importance[i] = grids[g * GRID_N + i];
    }
    g_base = g * CAPACITY;
    g_taken = 0;
    uint rng = rng_states[g];
    if (sampler_id == 0) {
        sample_fs();
    } else if (sampler_id == 1) {
        sample_fs_serpentine();
    } else if (sampler_id == 2) {
        sample_dither(rng);
    } else {
        sample_resample(rng);
    }
    rng_states[g] = rng;
    out_counts[g] = g_taken;
}
