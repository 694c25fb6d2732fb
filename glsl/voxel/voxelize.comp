#version 430
// Conservative voxelisation: every level-0 voxel that a triangle touches is marked, so
// a surface of any thinness leaves a closed layer of voxels that no ray crosses unseen.
// The voxels of a triangle's bounding box are tested with the separating axis test of
// Akenine-Möller ("Fast 3D triangle-box overlap testing", 2001). One invocation per job:
// job (t, k) tests voxels [k * VOXEL_JOB_SIZE, (k + 1) * VOXEL_JOB_SIZE) of triangle t's
// box (x fastest), because llvmpipe ends any loop after 65535 iterations.
layout(local_size_x = 64) in;

#define VOXEL_JOB_SIZE 4096  // keep in sync with fsgl/passes/voxels.py

#include "../visibility/voxel_grid.glsl"

layout(std430, binding = 0) readonly buffer Triangles { vec4 triangles[]; };  // 3 per triangle
layout(std430, binding = 1) readonly buffer Jobs { uvec2 jobs[]; };           // (triangle, k)
uniform uint first_job;
uniform uint job_count;

// The box grows by this many voxels on every side: float rounding never drops a voxel
// that a triangle touches (marking a neighbour too is harmless).
const float VOXEL_SLACK = 1e-3;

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
    ivec3 lo = max(ivec3(floor(min(v0, min(v1, v2)) - VOXEL_SLACK)), ivec3(0));
    ivec3 hi = min(ivec3(floor(max(v0, max(v1, v2)) + VOXEL_SLACK)), voxel_dims - 1);
    if (any(lessThan(hi, lo))) return;
    ivec3 size = hi - lo + 1;
    int count = size.x * size.y * size.z;
    vec3 h = vec3(0.5 + VOXEL_SLACK);
    for (int i = int(job.y) * VOXEL_JOB_SIZE; i < min(count, int(job.y + 1u) * VOXEL_JOB_SIZE); ++i) {
        ivec3 voxel = lo + ivec3(i % size.x, (i / size.x) % size.y, i / (size.x * size.y));
        vec3 c = vec3(voxel) + 0.5;
        if (triangle_overlaps_box(v0 - c, v1 - c, v2 - c, h)) voxel_mark(0, voxel);
    }
}
