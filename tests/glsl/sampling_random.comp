#version 430
// Test harness for glsl/common/random.glsl (tests/test_sampling_glsl.py): per input word v
// it writes pcg_hash(v), seed_for(uvec2(v, v ^ GOLDEN_RATIO_32), v * 7u, v % 3u) and DRAWS
// successive rand01 draws of a stream started at v (the draws as raw float bits).

layout(local_size_x = 64) in;

layout(std430, binding = BINDING_FREE_0) readonly buffer Words { uint words[]; };
layout(std430, binding = BINDING_FREE_1) writeonly buffer Hashes { uint hashes[]; };
layout(std430, binding = BINDING_FREE_2) writeonly buffer Seeds { uint seeds[]; };
layout(std430, binding = BINDING_FREE_3) writeonly buffer Draws { float draws[]; };

uniform int word_count;

#include "common/random.glsl"

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= word_count) {
        return;
    }
    uint v = words[i];
    hashes[i] = pcg_hash(v);
    seeds[i] = seed_for(uvec2(v, v ^ GOLDEN_RATIO_32), v * 7u, v % 3u);
    uint state = v;
    for (int k = 0; k < DRAWS; ++k) {
        draws[i * DRAWS + k] = rand01(state);
    }
}
