#version 430
// Test kernel for visibility/visibility.glsl: one shadow query per invocation, in the
// mode that the VISIBILITY define picks: rays[3i] = surface position, rays[3i+1] = its
// geometric normal (xyz; w the exact mode's offset), rays[3i+2] = direction (xyz; w unused);
// results[i] = 1 if occluded.
layout(local_size_x = 64) in;

#include "visibility/visibility.glsl"

layout(std430, binding = BINDING_FREE_0) readonly buffer Rays { vec4 rays[]; };
layout(std430, binding = BINDING_FREE_1) writeonly buffer Results { uint results[]; };
uniform int ray_count;

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= ray_count) return;
    shadow_rays_begin(uint(i));
    results[i] = occluded(rays[3 * i].xyz, rays[3 * i + 1].xyz, rays[3 * i + 1].w, rays[3 * i + 2].xyz) ? 1u : 0u;
}
