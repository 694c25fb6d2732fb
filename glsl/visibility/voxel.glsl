// `voxel` visibility: the shadow ray marched through the occupancy pyramid of
// voxel_grid.glsl. Empty cells are skipped at the coarsest level that is empty around
// the ray; an occupied level-0 voxel is a hit. Every level-0 voxel on the ray's path is
// visited (a cell is left through its exit face, never jumped over), so with the
// conservative voxelisation a surface of any thinness blocks the ray.
#include "voxel_grid.glsl"

// Self-shadowing: the voxels that the shading point's own surface marks lie within one
// voxel diagonal (sqrt 3 voxels) of it, so the ray starts that far out along the
// geometric normal. The price: occluders closer than that above a surface are missed
// (contact shadows shrink by about a voxel; fsgl/visibility/voxel.py).
uniform float voxel_normal_offset;  // in voxels
const int VOXEL_MAX_STEPS = 4096;   // a ray that has not ended by then counts as blocked
const float VOXEL_NUDGE = 1e-4;     // past a cell's exit face, in level-0 voxels

// t_max: the ray's length in world units (from `position`, before the offset).
bool voxel_occluded(vec3 position, vec3 normal, vec3 w, float t_max) {
    vec3 p = (position - voxel_origin) / voxel_size + normal * voxel_normal_offset;
    // |d| components below 1e-20 become +1e-20 (everywhere below, so the exit faces
    // agree with 1/d): 1/d stays finite and no 0 * inf = NaN appears.
    vec3 d = normalize(w);
    d = mix(d, vec3(1e-20), lessThan(abs(d), vec3(1e-20)));
    vec3 inv = 1.0 / d;
    vec3 t0 = (vec3(0.0) - p) * inv, t1 = (vec3(voxel_dims) - p) * inv;
    vec3 tmin = min(t0, t1), tmax = max(t0, t1);
    float t = max(0.0, max(tmin.x, max(tmin.y, tmin.z)));
    float t_end = min(min(tmax.x, min(tmax.y, tmax.z)), t_max / voxel_size);
    int level = 0;
    for (int i = 0; i < VOXEL_MAX_STEPS; ++i) {
        if (t >= t_end) return false;  // left the grid: nothing else is voxelised
        vec3 q = p + t * d;
        float size = float(1 << level);
        ivec3 cell = clamp(ivec3(floor(q / size)), ivec3(0), voxel_level_dims(level) - 1);
        if (voxel_occupied(level, cell)) {
            if (level == 0) return true;
            --level;               // look closer at the same point
            continue;
        }
        // Leave the empty cell through its exit face. Where that also leaves its parent
        // (which was occupied, or we would not be here), try the coarser level.
        vec3 exit_plane = (vec3(cell) + step(vec3(0.0), d)) * size;
        vec3 t_exit = (exit_plane - p) * inv;
        t = max(t, min(t_exit.x, min(t_exit.y, t_exit.z))) + VOXEL_NUDGE;
        ivec3 next = ivec3(floor((p + t * d) / size));
        if (level + 1 < voxel_levels && any(notEqual(next >> 1, cell >> 1))) ++level;
    }
    return true;
}
