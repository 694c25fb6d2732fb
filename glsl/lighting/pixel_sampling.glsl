// What every sampler's estimate() draws on: the pixel's random streams. `seed` and
// `pass_index` are the lighting pass's uniforms. Needs common/random.glsl.

// GOLDEN_RATIO_32 (2^32 / phi) is a define of every program (fsgl/shared_constants.py).

// Per-pixel random stream for `stream`; a new one in every pass.
uint pass_rng(uvec2 pixel, uint stream) {
    return seed_for(pixel, seed + pass_index * GOLDEN_RATIO_32, stream);
}
