#version 430
// Test harness for glsl/gbuffer/shading_normal.glsl (tests/test_shading_normal.py): per case
// (n, ng, to_eye) it writes facing_geometric(ng, to_eye) and shading_normal(n, that, to_eye).

layout(local_size_x = 64) in;

layout(std430, binding = BINDING_FREE_0) readonly buffer Cases { vec4 cases[]; };  // 3 per case
layout(std430, binding = BINDING_FREE_1) writeonly buffer Results { vec4 results[]; };  // 2 per case

uniform int case_count;

#include "gbuffer/shading_normal.glsl"

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= case_count) {
        return;
    }
    vec3 to_eye = cases[3 * i + 2].xyz;
    vec3 ng = facing_geometric(cases[3 * i + 1].xyz, to_eye);
    results[2 * i] = vec4(ng, 0.0);
    results[2 * i + 1] = vec4(shading_normal(cases[3 * i].xyz, ng, to_eye), 0.0);
}
