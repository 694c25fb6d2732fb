// Random numbers shared bit for bit with fsgl/sampling/random.py (see there for why).
// Pure uint32 arithmetic plus one exact int->float conversion, so every conformant
// driver returns the same values as numpy.

// PCG_MULTIPLIER, PCG_INCREMENT, PCG_OUTPUT_MULTIPLIER, PCG4D_*, the stream numbers
// STREAM_* for seed_for() and INV_2_24 are defines of every program (fsgl/shared_constants.py).

// PCG's RXS-M-XS output permutation.
uint pcg_output(uint s) {
    uint word = ((s >> ((s >> 28u) + 4u)) ^ s) * PCG_OUTPUT_MULTIPLIER;
    return (word >> 22u) ^ word;
}

// Jarzynski & Olano 2020 "pcg" hash: one LCG step, then the output permutation.
uint pcg_hash(uint v) {
    return pcg_output(v * PCG_MULTIPLIER + PCG_INCREMENT);
}

// Jarzynski & Olano 2020 "pcg4d": four words in, four mixed words out.
uvec4 pcg4d(uvec4 v) {
    v = v * PCG4D_MULTIPLIER + PCG4D_INCREMENT;
    v.x += v.y * v.w; v.y += v.z * v.x; v.z += v.x * v.y; v.w += v.y * v.z;
    v ^= v >> 16u;
    v.x += v.y * v.w; v.y += v.z * v.x; v.z += v.x * v.y; v.w += v.y * v.z;
    return v;
}

// Initial stream state for one pixel, frame seed and consumer stream.
uint seed_for(uvec2 pixel, uint seed, uint stream) {
    return pcg4d(uvec4(pixel, seed, stream)).x;
}

// Advance the stream (an LCG step) and return the permuted new state.
uint pcg_next(inout uint state) {
    state = state * PCG_MULTIPLIER + PCG_INCREMENT;
    return pcg_output(state);
}

// Uniform float in [0, 1) from the top 24 bits: exact in float32, identical to numpy.
float rand01(inout uint state) {
    return float(pcg_next(state) >> 8u) * INV_2_24;
}
