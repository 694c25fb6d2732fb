// occluded(origin, w): does the scene block the ray origin + t w, t > 0? The VISIBILITY
// define picks the mode (fsgl/visibility.py): 0 exact BVH, 1 voxel march, 2 cube map.
// All three are included (the loader's #include is textual); the unused ones compile away.
#ifndef VISIBILITY
#define VISIBILITY 0
#endif
#include "bvh.glsl"
#include "voxel.glsl"
#include "cube.glsl"

bool occluded(vec3 origin, vec3 w) {
#if VISIBILITY == 0
    return bvh_occluded(origin, w, 1e30);
#elif VISIBILITY == 1
    return voxel_occluded(origin, w);
#elif VISIBILITY == 2
    return cube_occluded(origin, w);
#else
#error "VISIBILITY must be 0 (exact), 1 (voxel) or 2 (cube)"
#endif
}
