#version 430
// Test kernel for visibility/cube.glsl: one shadow ray per invocation, answered by the
// distance cubes and by the exact BVH (tests/test_visibility_cube.py compares them).
// rays[2i] = (origin, 0), rays[2i+1] = (dir, 0); results[i] = (cube, exact, 0, 0).
layout(local_size_x = 64) in;

#include "../visibility/bvh.glsl"
#include "../visibility/cube.glsl"

layout(std430, binding = 2) readonly buffer Rays { vec4 rays[]; };
layout(std430, binding = 3) writeonly buffer Results { vec4 results[]; };
uniform int ray_count;

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= ray_count) return;
    vec3 origin = rays[2 * i].xyz, dir = rays[2 * i + 1].xyz;
    results[i] = vec4(cube_occluded(origin, dir) ? 1.0 : 0.0, bvh_occluded(origin, dir, 1e30) ? 1.0 : 0.0, 0.0, 0.0);
}
