// The voxel occupancy pyramid that fsgl/visibility/voxel.py builds: one bit per voxel, in
// one storage buffer, level after level. Level 0 has voxel_dims cells of voxel_size
// world units from voxel_origin; a cell of level l covers 2^l level-0 cells per axis
// and is occupied when any of them is. Within a level, bits run x fastest, and every
// row (fixed y, z) starts a new 32-bit word, so that downsample.comp works word-wise.

#define VOXEL_MAX_LEVELS 16  // keep in sync with fsgl/visibility/voxel.py

layout(std430, binding = BINDING_VOXEL_BITS) buffer VoxelBits { uint voxel_bits[]; };

uniform vec3 voxel_origin;   // world position of the grid's corner
uniform float voxel_size;    // world edge length of a level-0 voxel
uniform ivec3 voxel_dims;    // level-0 cells per axis
uniform int voxel_levels;    // levels in the pyramid, >= 1
uniform uint voxel_level_offset[VOXEL_MAX_LEVELS];  // first bit of each level

ivec3 voxel_level_dims(int level) {
    return (voxel_dims + (1 << level) - 1) >> level;
}

uint voxel_row_words(int level) {
    return (uint(voxel_level_dims(level).x) + 31u) >> 5u;
}

// The first word of row (y, z) of `level`.
uint voxel_row_start(int level, int y, int z) {
    uint row = uint(y) + uint(voxel_level_dims(level).y) * uint(z);
    return (voxel_level_offset[level] >> 5u) + row * voxel_row_words(level);
}

uint voxel_bit_index(int level, ivec3 cell) {
    return (voxel_row_start(level, cell.y, cell.z) << 5u) + uint(cell.x);
}

bool voxel_occupied(int level, ivec3 cell) {
    uint bit = voxel_bit_index(level, cell);
    return (voxel_bits[bit >> 5u] & (1u << (bit & 31u))) != 0u;
}

void voxel_mark(int level, ivec3 cell) {
    uint bit = voxel_bit_index(level, cell);
    atomicOr(voxel_bits[bit >> 5u], 1u << (bit & 31u));
}
