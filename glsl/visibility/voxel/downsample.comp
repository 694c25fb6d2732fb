#version 430
// One level of the occupancy pyramid: a cell of `level` is occupied when any of its
// (up to) 8 cells of level - 1 is. One invocation per 32-bit word of `level`: the word
// covers 32 cells of a row, whose children are 64 bits in each of (up to) 4 rows below.
layout(local_size_x = 64) in;

#include "../voxel_grid.glsl"

uniform int level;
uniform uint first_word;
uniform uint word_count;

// Bit i of the result is bit 2i | bit 2i+1 of the 64 bits (lo, hi).
uint pairs_or(uint lo, uint hi) {
    uint result = 0u;
    for (int i = 0; i < 16; ++i) {
        result |= (((lo >> (2 * i)) | (lo >> (2 * i + 1))) & 1u) << i;
        result |= (((hi >> (2 * i)) | (hi >> (2 * i + 1))) & 1u) << (i + 16);
    }
    return result;
}

void main() {
    if (gl_GlobalInvocationID.x >= word_count) return;
    uint index = first_word + gl_GlobalInvocationID.x;
    ivec3 dims = voxel_level_dims(level), below = voxel_level_dims(level - 1);
    uint row_words = voxel_row_words(level), below_words = voxel_row_words(level - 1);
    uint word = index % row_words, row = index / row_words;
    int y = int(row % uint(dims.y)), z = int(row / uint(dims.y));
    uint lo = 0u, hi = 0u;
    for (int k = 0; k < 4; ++k) {
        int cy = 2 * y + (k & 1), cz = 2 * z + (k >> 1);
        if (cy >= below.y || cz >= below.z) continue;
        uint start = voxel_row_start(level - 1, cy, cz);
        // Bits past the row's end are 0 in every row, so whole words can be ORed.
        if (2u * word < below_words) lo |= voxel_bits[start + 2u * word];
        if (2u * word + 1u < below_words) hi |= voxel_bits[start + 2u * word + 1u];
    }
    voxel_bits[voxel_row_start(level, y, z) + word] = pairs_or(lo, hi);
}
