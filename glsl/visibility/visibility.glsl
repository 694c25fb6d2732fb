// occluded(position, normal, w): does the scene block the shadow ray that leaves surface
// point `position` (geometric normal `normal`, toward w's side) in direction w? The
// VISIBILITY define picks the mode (fsgl/visibility.py): 0 exact BVH, 1 voxel march,
// 2 cube map. Each mode moves the origin off the surface in its own way.
// All three are included (the loader's #include is textual); the unused ones compile away.
#ifndef VISIBILITY
#define VISIBILITY 0
#endif
#include "bvh.glsl"
#include "voxel.glsl"
#include "cube.glsl"

uniform float shadow_offset;  // along the normal, 1e-4 x the scene diagonal (fsgl/geometry.py)

bool occluded(vec3 position, vec3 normal, vec3 w) {
#if VISIBILITY == 0
    return bvh_occluded(position + normal * shadow_offset, w, 1e30);
#elif VISIBILITY == 1
    return voxel_occluded(position, normal, w);
#elif VISIBILITY == 2
    return cube_occluded(position + normal * shadow_offset, w);
#elif VISIBILITY == 3
    return false;  // no shadows: tools/bench_visibility.py times the pass without visibility
#else
#error "VISIBILITY must be 0 (exact), 1 (voxel), 2 (cube) or 3 (none, benchmarks only)"
#endif
}
