// `reference`: the balance-heuristic pair on a shifted R2 sequence (numpy twin:
// fsgl/sampling/reference.py). Pass `pass_index` covers pairs
// [pass_index * M/2, (pass_index + 1) * M/2); the shift is the same in every pass,
// so that the passes together walk one low-discrepancy sequence.
#include "mis_terms.glsl"

// R2 low-discrepancy sequence (Roberts 2018) in 0.32 fixed point, so that index k is
// exact for any k; a per-pixel random shift (Cranley-Patterson) keeps it unbiased.
vec2 r2_point(uint k, uvec2 shift) {
    uvec2 x = shift + k * uvec2(R2_STEP_X, R2_STEP_Y);
    return vec2(x >> 8u) * INV_2_24;
}

vec3 estimate(Surface s, uvec2 pixel) {
    uint rng = seed_for(pixel, seed, STREAM_REFERENCE);
    uvec2 shift_brdf = uvec2(pcg_next(rng), pcg_next(rng));
    uvec2 shift_env = uvec2(pcg_next(rng), pcg_next(rng));
    int pairs = max(1, pass_spp / 2);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < pairs; ++k) {
        uint index = pass_index * uint(pairs) + uint(k);
        sum += mis_brdf_term(s, r2_point(index, shift_brdf), float(pairs), float(pairs));
        sum += mis_env_term(s, r2_point(index, shift_env), float(pairs), float(pairs));
    }
    return sum;
}
