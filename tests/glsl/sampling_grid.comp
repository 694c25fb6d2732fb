#version 430
// Test harness for the grid samplers (tests/test_sampling_glsl.py): one invocation runs
// the select_cells() of the sampler file that SAMPLER_GLSL names (the registry's
// Sampler.glsl) on one grid and records every grid_take(cell, weight) call, the call
// count and the final rng state.
// Defines: SAMPLER_GLSL, GRID_R1, GRID_R2, CAPACITY (records kept per grid); uniform pass_spp (M).

layout(local_size_x = 16) in;

layout(std430, binding = BINDING_FREE_0) readonly buffer Grids { float grids[]; };
layout(std430, binding = BINDING_FREE_1) buffer Rng { uint rng_states[]; };
layout(std430, binding = BINDING_FREE_2) writeonly buffer Cells { int out_cells[]; };
layout(std430, binding = BINDING_FREE_3) writeonly buffer Weights { float out_weights[]; };
layout(std430, binding = BINDING_FREE_4) writeonly buffer Counts { int out_counts[]; };

uniform int grid_count;

int g_base;
int g_taken;

#include SAMPLER_GLSL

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
    select_cells(rng);
    rng_states[g] = rng;
    out_counts[g] = g_taken;
}
