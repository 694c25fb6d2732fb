// Random numbers shared bit for bit with fsgl/sampling/random.py (see there for why).
// Pure uint32 arithmetic plus one exact int->float conversion, so every conformant
// driver returns the same values as numpy.

const uint PCG_MULTIPLIER = 747796405u;
const uint PCG_INCREMENT = 2891336453u;

// Stream numbers for seed_for(), one per consumer (same values as random.py).
const uint STREAM_BRDF = 0u;
const uint STREAM_DITHER = 1u;
const uint STREAM_RESAMPLE = 2u;
const uint STREAM_ENV = 3u;
const uint STREAM_MIS_BRDF = 4u;
const uint STREAM_MIS_ENV = 5u;
const uint STREAM_REFERENCE = 6u;
const uint STREAM_FS_MIS_GRID = 7u;
const uint STREAM_FS_MIS_ENV = 8u;
const uint STREAM_FS_PRODUCT = 9u;
const uint STREAM_SHADOW_RAYS = 10u;

// PCG's RXS-M-XS output permutation.
uint pcg_output(uint s) {
    uint word = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    return (word >> 22u) ^ word;
}

// Jarzynski & Olano 2020 "pcg" hash: one LCG step, then the output permutation.
uint pcg_hash(uint v) {
    return pcg_output(v * PCG_MULTIPLIER + PCG_INCREMENT);
}

// Jarzynski & Olano 2020 "pcg4d": four words in, four mixed words out.
uvec4 pcg4d(uvec4 v) {
    v = v * 1664525u + 1013904223u;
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
    return float(pcg_next(state) >> 8u) * (1.0 / 16777216.0);
}
