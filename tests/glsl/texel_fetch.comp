#version 430
// Benchmark kernel for tools/bench_texel_fetch.py: each invocation reads FETCHES texels at
// pseudo-random items of one table, the same items from either layout, and sums them.
// BUFFER_TEXTURE 1: item i is texel i of a buffer texture; 0: texel (i mod 4096,
// i div 4096) of a 2D texture (the layout fsgl's tables and BVH had before).
// UINT4 1: RGBA32UI texels (the BVH's nodes); 0: R32F (the sampling tables).
layout(local_size_x = 64) in;

#include "common/random.glsl"

#if UINT4
#define TEXEL uvec4
#else
#define TEXEL float
#endif

#if BUFFER_TEXTURE && UINT4
uniform usamplerBuffer table;
#elif BUFFER_TEXTURE
uniform samplerBuffer table;
#elif UINT4
uniform usampler2D table;
#else
uniform sampler2D table;
#endif

layout(std430, binding = BINDING_FREE_0) writeonly buffer Sums { vec4 sums[]; };
uniform uint items;
uniform int rounds;

TEXEL fetch(uint i) {
#if BUFFER_TEXTURE && UINT4
    return texelFetch(table, int(i));
#elif BUFFER_TEXTURE
    return texelFetch(table, int(i)).r;
#elif UINT4
    return texelFetch(table, ivec2(i & 4095u, i >> 12), 0);
#else
    return texelFetch(table, ivec2(i & 4095u, i >> 12), 0).r;
#endif
}

void main() {
    uint state = gl_GlobalInvocationID.x;
    vec4 sum = vec4(0.0);
    for (int r = 0; r < rounds; ++r) {
        // FETCHES independent reads per round (as a BVH node's two texels, or a table
        // walk's neighbours): the compiler may overlap them.
        for (int k = 0; k < FETCHES; ++k) {
            TEXEL t = fetch(pcg_next(state) % items);
#if UINT4
            sum += vec4(t & 0xFFu);
#else
            sum.x += t;
#endif
        }
    }
    sums[gl_GlobalInvocationID.x] = sum;
}
