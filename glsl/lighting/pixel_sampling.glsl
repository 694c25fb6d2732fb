// What every sampler's estimate() draws on: the pixel's random streams and the
// cosine-weighted direction of a primary sample. `seed` and `pass_index` are the
// lighting pass's uniforms. Needs surface.glsl, common/hemisphere.glsl, common/random.glsl.

// GOLDEN_RATIO_32 (2^32 / phi) is a define of every program (fsgl/shared_constants.py).

// Per-pixel random stream for `stream`; a new one in every pass.
uint pass_rng(uvec2 pixel, uint stream) {
    return seed_for(pixel, seed + pass_index * GOLDEN_RATIO_32, stream);
}

// One cosine-weighted direction from primary sample u; J * cos / pi = 1.
vec3 brdf_direction(Surface s, vec2 u) {
    return to_world(cosine_warp(u), s.tangent, s.bitangent, s.normal);
}
