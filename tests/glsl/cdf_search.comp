#version 430
// Test harness for glsl/common/cdf_search.glsl (tests/test_cdf_guide.py): per point (t, x)
// the whole search's answer for x and the guided one's, over one CDF and its guide.

layout(local_size_x = 64) in;

layout(std430, binding = BINDING_FREE_0) readonly buffer Cdf { float cdf[]; };
layout(std430, binding = BINDING_FREE_1) readonly buffer Guide { float guide[]; };
layout(std430, binding = BINDING_FREE_2) readonly buffer Points { vec2 points[]; };
layout(std430, binding = BINDING_FREE_3) writeonly buffer Found { ivec2 found[]; };

uniform int point_count, steps, cells;

#include "common/cdf_search.glsl"

float cdf_at(int i) { return cdf[i]; }
float guide_at(int i) { return guide[i]; }

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= point_count) {
        return;
    }
    vec2 p = points[i];
    int whole, guided;
    ENV_SEARCH(cdf_at, 0, steps, p.y, whole)
    ENV_GUIDED_SEARCH(cdf_at, 0, guide_at, 0, cells, p.x, p.y, guided)
    found[i] = ivec2(whole, guided);
}
