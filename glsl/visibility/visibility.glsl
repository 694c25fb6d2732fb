// occluded(position, normal, offset, w): does the scene block the shadow ray that leaves
// surface point `position` (geometric normal `normal`, toward w's side) in unit direction w?
// `offset` is how far the exact mode's ray starts off the surface along the normal: its
// triangle's float error bound (fsgl.geometry.shadow_offsets, the G-buffer's material.w).
// occluded_within(..., t_max): within distance t_max of it (a point light's). The
// VISIBILITY define picks the mode, and one VISIBILITY_<MODE> define per mode names its
// number: fsgl.visibility.visibility_defines(mode) gives them all (fsgl/visibility/).
// Each mode moves the origin off the surface in its own way.
// All three are included (the loader's #include is textual); the unused ones compile away.
#if !defined(VISIBILITY) || !defined(VISIBILITY_EXACT) || !defined(VISIBILITY_NONE)
#error "visibility.glsl needs the defines of fsgl.visibility.visibility_defines(mode)"
#endif
#include "bvh.glsl"
#include "voxel.glsl"
#include "cube.glsl"

// Start a pixel's (or a test ray's) shadow queries: `key` seeds what a mode varies per
// query (the cube march's jitter, the exact mode's "blend" decisions), so that a query's
// outcome depends on the pixel and its order among the pixel's queries, not on the last
// bits of its floats.
void shadow_rays_begin(uint key) {
    cube_rays_begin(key);
    bvh_rays_begin(key);  // a "blend" surface's decisions (exact mode)
}

uniform float shadow_offset;  // the cube mode's, along the normal (fsgl/geometry.py: CUBE_SHADOW_OFFSET_RELATIVE)

const float UNLIMITED = 1e30;  // a shadow ray's t_max toward the environment

// Where the exact and cube modes' rays start: off the surface along its normal, by its
// triangle's own offset (exact) or by the cube mode's.
vec3 moved_origin(vec3 position, vec3 normal, float offset) {
#if VISIBILITY == VISIBILITY_CUBE
    return position + normal * shadow_offset;
#else
    return position + normal * offset;
#endif
}

bool occluded_within(vec3 position, vec3 normal, float offset, vec3 w, float t_max) {
#if VISIBILITY == VISIBILITY_EXACT
    return bvh_occluded(moved_origin(position, normal, offset), w, t_max);
#elif VISIBILITY == VISIBILITY_VOXEL
    return voxel_occluded(position, normal, w, t_max);
#elif VISIBILITY == VISIBILITY_CUBE
    return cube_occluded(moved_origin(position, normal, offset), w, t_max);
#elif VISIBILITY == VISIBILITY_NONE
    return false;  // no shadows: tools/bench_visibility.py times the pass without visibility
#else
#error "VISIBILITY must be one of VISIBILITY_EXACT, _VOXEL, _CUBE or _NONE (benchmarks only)"
#endif
}

bool occluded(vec3 position, vec3 normal, float offset, vec3 w) {
    return occluded_within(position, normal, offset, w, UNLIMITED);
}

// Is surface point `target` (on an emitter, glsl/lighting/emitters.glsl) hidden from
// `position`? The ray leaves the moved origin toward the target itself (aimed from the
// surface point, the offset could bring it to the target's plane early) and stops short
// of it by a relative 1e-4, or for voxels by the two voxel diagonals within which the
// target's own voxels lie.
bool occluded_to_point(vec3 position, vec3 normal, float offset, vec3 target) {
#if VISIBILITY == VISIBILITY_EXACT || VISIBILITY == VISIBILITY_CUBE
    vec3 origin = moved_origin(position, normal, offset);
    vec3 to_target = target - origin;
    float distance = length(to_target);
    if (!(distance > 0.0)) return false;
#if VISIBILITY == VISIBILITY_EXACT
    return bvh_occluded(origin, to_target / distance, distance * (1.0 - 1e-4));
#else
    return cube_occluded(origin, to_target / distance, distance * (1.0 - 1e-4));
#endif
#elif VISIBILITY == VISIBILITY_VOXEL
    vec3 to_target = target - position;
    float distance = length(to_target);
    float margin = 1e-4 * distance + 2.0 * voxel_normal_offset * voxel_size;
    return distance > margin && voxel_occluded(position, normal, to_target / distance, distance - margin);
#else
    return false;
#endif
}
