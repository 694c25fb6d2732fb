#version 430
// Conservative voxelisation: every level-0 voxel that a triangle touches is marked, so
// a surface of any thinness leaves a closed layer of voxels that no ray crosses unseen.
// Candidates are the voxels near the triangle's plane: in each column of its bounding
// box along the plane's dominant axis, the (at most 4) voxels that the plane crosses
// over the column's square; each is tested with the separating axis test of
// Akenine-Möller ("Fast 3D triangle-box overlap testing", 2001). One invocation per job:
// job (t, k) takes columns [k * VOXEL_JOB_COLUMNS, (k + 1) * VOXEL_JOB_COLUMNS) of
// triangle t (first axis fastest), since llvmpipe ends any loop after 65535 iterations.
// With VOXEL_ALPHA (a scene with cut-out surfaces), a cut-out triangle marks a voxel only
// where it covers the point nearest the voxel's centre (voxel_covers).
layout(local_size_x = 64) in;

#define VOXEL_JOB_COLUMNS 1024  // keep in sync with fsgl/visibility/voxel.py

#include "../voxel_grid.glsl"

// 3 per triangle, the corners; w of the first: 1 + its cut-out record, 0 opaque (fsgl/visibility/voxel.py).
layout(std430, binding = BINDING_VOXELIZE_TRIANGLES) readonly buffer Triangles { vec4 triangles[]; };
layout(std430, binding = BINDING_VOXELIZE_JOBS) readonly buffer Jobs { uvec2 jobs[]; };  // (triangle, k)
uniform uint first_job;
uniform uint job_count;

// The box grows by this many voxels on every side: float rounding never drops a voxel
// that a triangle touches (marking a neighbour too is harmless).
const float VOXEL_SLACK = 1e-3;

#if VOXEL_ALPHA
#include "../../common/atlas.glsl"
#include "../cut_out.glsl"

// Does cut-out triangle `record` (corners v0, v0 + e1, v0 + e2) cover the voxel centred at
// `centre`? Its coverage where the centre projects onto it (the weights clamped into the
// triangle), against the cutoff for "mask" and one half for "blend": a voxel is all or nothing.
bool voxel_covers(int record, vec3 v0, vec3 e1, vec3 e2, vec3 centre) {
    vec3 d = centre - v0;
    float d00 = dot(e1, e1), d01 = dot(e1, e2), d11 = dot(e2, e2);
    vec2 w = vec2(d11 * dot(d, e1) - d01 * dot(d, e2), d00 * dot(d, e2) - d01 * dot(d, e1))
             / (d00 * d11 - d01 * d01);  // the plane's point nearest the centre
    w = max(w, vec2(0.0));
    w /= max(1.0, w.x + w.y);
    return cut_out_covers(cut_out_at(record, w));
}
#endif

bool axis_separates(vec3 axis, vec3 v0, vec3 v1, vec3 v2, vec3 half_size) {
    float p0 = dot(axis, v0), p1 = dot(axis, v1), p2 = dot(axis, v2);
    float r = dot(half_size, abs(axis));
    return min(p0, min(p1, p2)) > r || max(p0, max(p1, p2)) < -r;
}

// Triangle (v0, v1, v2) relative to the box centre against the box [-h, h]^3.
bool triangle_overlaps_box(vec3 v0, vec3 v1, vec3 v2, vec3 h) {
    vec3 e[3] = vec3[3](v1 - v0, v2 - v1, v0 - v2);
    for (int i = 0; i < 3; ++i) {       // the 9 edge x box-axis cross products
        if (axis_separates(vec3(0.0, -e[i].z, e[i].y), v0, v1, v2, h)) return false;
        if (axis_separates(vec3(e[i].z, 0.0, -e[i].x), v0, v1, v2, h)) return false;
        if (axis_separates(vec3(-e[i].y, e[i].x, 0.0), v0, v1, v2, h)) return false;
    }
    vec3 n = cross(e[0], e[1]);         // the triangle's plane (the box axes were culled by the caller)
    return abs(dot(n, v0)) <= dot(h, abs(n));
}

void main() {
    if (gl_GlobalInvocationID.x >= job_count) return;
    uvec2 job = jobs[first_job + gl_GlobalInvocationID.x];
    // In voxel units: voxel (i, j, k) is the box [i, i+1] x [j, j+1] x [k, k+1].
    vec3 v0 = (triangles[3u * job.x].xyz - voxel_origin) / voxel_size;
    vec3 v1 = (triangles[3u * job.x + 1u].xyz - voxel_origin) / voxel_size;
    vec3 v2 = (triangles[3u * job.x + 2u].xyz - voxel_origin) / voxel_size;
#if VOXEL_ALPHA
    int record = int(triangles[3u * job.x].w) - 1;  // -1: opaque
#endif
    vec3 n = cross(v1 - v0, v2 - v0);
    vec3 an = abs(n);
    if (max(an.x, max(an.y, an.z)) == 0.0) return;  // degenerate: blocks no ray (as in the BVH)
    int a = an.x >= an.y && an.x >= an.z ? 0 : (an.y >= an.z ? 1 : 2);  // dominant axis
    int u = (a + 1) % 3, v = (a + 2) % 3;
    ivec3 lo = max(ivec3(floor(min(v0, min(v1, v2)) - VOXEL_SLACK)), ivec3(0));
    ivec3 hi = min(ivec3(floor(max(v0, max(v1, v2)) + VOXEL_SLACK)), voxel_dims - 1);
    if (any(lessThan(hi, lo))) return;
    int size_u = hi[u] - lo[u] + 1, columns = size_u * (hi[v] - lo[v] + 1);
    // The plane as p_a = base + gu * p_u + gv * p_v, |gu|, |gv| <= 1.
    float gu = -n[u] / n[a], gv = -n[v] / n[a];
    float base = v0[a] - gu * v0[u] - gv * v0[v];
    vec3 h = vec3(0.5 + VOXEL_SLACK);
    int first = int(job.y) * VOXEL_JOB_COLUMNS;
    for (int c = first; c < min(columns, first + VOXEL_JOB_COLUMNS); ++c) {
        ivec3 voxel;
        voxel[u] = lo[u] + c % size_u;
        voxel[v] = lo[v] + c / size_u;
        // The plane's extent along a over the column's square (its corners).
        float p00 = base + gu * float(voxel[u]) + gv * float(voxel[v]);
        float low = p00 + min(gu, 0.0) + min(gv, 0.0), high = p00 + max(gu, 0.0) + max(gv, 0.0);
        int w0 = max(lo[a], int(floor(low - VOXEL_SLACK))), w1 = min(hi[a], int(floor(high + VOXEL_SLACK)));
        for (int w = w0; w <= w1; ++w) {
            voxel[a] = w;
            vec3 centre = vec3(voxel) + 0.5;
            if (!triangle_overlaps_box(v0 - centre, v1 - centre, v2 - centre, h)) continue;
#if VOXEL_ALPHA
            if (record >= 0 && !voxel_covers(record, v0, v1 - v0, v2 - v0, centre)) continue;
#endif
            voxel_mark(0, voxel);
        }
    }
}
