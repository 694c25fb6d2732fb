// The voxel occupancy pyramid that fsgl/passes/voxels.py builds: one bit per voxel, in
// one storage buffer, level after level. Level 0 has voxel_dims cells of voxel_size
// world units from voxel_origin; a cell of level l covers 2^l level-0 cells per axis
// and is occupied when any of them is. Bits are in x-fastest order within a level.

#define VOXEL_BINDING 6     // keep in sync with fsgl/passes/voxels.py
#define VOXEL_MAX_LEVELS 16

layout(std430, binding = VOXEL_BINDING) buffer VoxelBits { uint voxel_bits[]; };

uniform vec3 voxel_origin;   // world position of the grid's corner
uniform float voxel_size;    // world edge length of a level-0 voxel
uniform ivec3 voxel_dims;    // level-0 cells per axis
uniform int voxel_levels;    // levels in the pyramid, >= 1
uniform uint voxel_level_offset[VOXEL_MAX_LEVELS];  // first bit of each level

ivec3 voxel_level_dims(int level) {
    return (voxel_dims + (1 << level) - 1) >> level;
}

uint voxel_bit_index(int level, ivec3 cell) {
    ivec3 dims = voxel_level_dims(level);
    return voxel_level_offset[level] + uint(cell.x) + uint(dims.x) * (uint(cell.y) + uint(dims.y) * uint(cell.z));
}

bool voxel_occupied(int level, ivec3 cell) {
    uint bit = voxel_bit_index(level, cell);
    return (voxel_bits[bit >> 5u] & (1u << (bit & 31u))) != 0u;
}

void voxel_mark(int level, ivec3 cell) {
    uint bit = voxel_bit_index(level, cell);
    atomicOr(voxel_bits[bit >> 5u], 1u << (bit & 31u));
}
