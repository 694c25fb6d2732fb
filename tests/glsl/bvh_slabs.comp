#version 430
// Test kernel for visibility/bvh.glsl's box test (tests/test_bvh.py): per ray i, the entry
// distance of the ray into one box of grid planes, or -1, as the traversal computes it.
// rays[4i] = (origin, tmax), rays[4i+1] = (dir, 0), rays[4i+2] = (q_lo, 0), rays[4i+3] = (q_hi, 0).
layout(local_size_x = 64) in;

#include "visibility/bvh.glsl"

layout(std430, binding = BINDING_FREE_0) readonly buffer Rays { vec4 rays[]; };
layout(std430, binding = BINDING_FREE_1) writeonly buffer Entries { float entries[]; };
uniform int ray_count;

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= ray_count) return;
    vec4 origin = rays[4 * i], dir = rays[4 * i + 1];
    BvhSlabs slabs = bvh_slabs(origin.xyz, bvh_inverse_direction(dir.xyz));
    entries[i] = bvh_box_entry(rays[4 * i + 2].xyz, rays[4 * i + 3].xyz, slabs, origin.w);
}
