#version 430
// One level of the occupancy pyramid: a cell of `level` is occupied when any of its
// (up to) 8 cells of level - 1 is. One invocation per cell of `level`.
layout(local_size_x = 64) in;

#include "../visibility/voxel_grid.glsl"

uniform int level;
uniform uint first_cell;
uniform uint cell_count;

void main() {
    if (gl_GlobalInvocationID.x >= cell_count) return;
    uint index = first_cell + gl_GlobalInvocationID.x;
    ivec3 dims = voxel_level_dims(level), below = voxel_level_dims(level - 1);
    ivec3 cell = ivec3(int(index % uint(dims.x)), int((index / uint(dims.x)) % uint(dims.y)),
                       int(index / uint(dims.x * dims.y)));
    for (int k = 0; k < 8; ++k) {
        ivec3 child = 2 * cell + ivec3(k & 1, (k >> 1) & 1, k >> 2);
        if (all(lessThan(child, below)) && voxel_occupied(level - 1, child)) {
            voxel_mark(level, cell);
            return;
        }
    }
}
