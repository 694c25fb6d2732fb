#version 430
// Test and benchmark kernel for visibility/bvh.glsl: one ray per invocation.
// rays[2i] = (origin, tmax), rays[2i+1] = (dir, unused); results[i] = (occluded, t, triangle).
// Define CLOSEST_HIT 0 to drop the closest-hit query (t = -1, triangle = -1), so that
// a benchmark times bvh_occluded alone; with BVH_COUNT_VISITS too, results[i] =
// (occluded, interior nodes visited, triangles tested, 0) of bvh_occluded.
layout(local_size_x = 64) in;

#include "visibility/bvh.glsl"

#ifndef CLOSEST_HIT
#define CLOSEST_HIT 1
#endif

layout(std430, binding = BINDING_FREE_0) readonly buffer Rays { vec4 rays[]; };
layout(std430, binding = BINDING_FREE_1) writeonly buffer Results { vec4 results[]; };
uniform int ray_count;

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= ray_count) return;
    vec4 a = rays[2 * i], b = rays[2 * i + 1];
    float occluded = bvh_occluded(a.xyz, b.xyz, a.w) ? 1.0 : 0.0;
    float t = -1.0;
    int triangle = -1;
#if CLOSEST_HIT
    t = bvh_closest_hit(a.xyz, b.xyz, a.w, triangle);
#elif defined(BVH_COUNT_VISITS)
    t = float(bvh_visited_nodes);
    triangle = bvh_tested_triangles;
#endif
    results[i] = vec4(occluded, t, float(triangle), 0.0);
}
