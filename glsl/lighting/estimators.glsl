// Per-pixel (non-grid) estimators of L(x) = ∫ Lenv ρ/π max(0, n·w) v dw (design.md 6).
// Each returns the radiance estimate from SPP visibility-tested samples for one pass;
// `seed` and `pass_index` are the lighting pass's uniforms.
// Needs surface.glsl, env_sampling.glsl, frame.glsl, random.glsl.

const uint GOLDEN_RATIO_32 = 0x9E3779B9u;

// Per-pixel random stream for `stream`; a new one in every pass.
uint pass_rng(uvec2 pixel, uint stream) {
    return seed_for(pixel, seed + pass_index * GOLDEN_RATIO_32, stream);
}

// One cosine-weighted direction from primary sample u; J * cos / pi = 1.
vec3 brdf_direction(Surface s, vec2 u) {
    return to_world(cosine_warp(u), s.tangent, s.bitangent, s.normal);
}

// `brdf`: cosine-weighted hemisphere sampling; each sample's weight is ρ exactly.
vec3 estimate_brdf(Surface s, uvec2 pixel) {
    uint rng = pass_rng(pixel, STREAM_BRDF);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < SPP; ++k) {
        vec2 u = vec2(rand01(rng), rand01(rng));
        vec3 w = brdf_direction(s, u);
        sum += env_radiance(w) * visibility(s, w);
    }
    return s.albedo * sum / float(SPP);
}

// `env`: environment importance sampling over the whole map (luminance x sin(theta)).
vec3 estimate_env(Surface s, uvec2 pixel) {
    uint rng = pass_rng(pixel, STREAM_ENV);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < SPP; ++k) {
        vec2 u = vec2(rand01(rng), rand01(rng));
        float pe;
        vec3 w = env_sample(u, pe);
        float cos_w = dot(s.normal, w);
        if (cos_w > 0.0 && pe > 0.0) sum += env_radiance(w) * visibility(s, w) * (cos_w * INV_PI / pe);
    }
    return s.albedo * sum / float(SPP);
}

// Balance heuristic over nb cosine and ne environment samples (Veach 1997): every
// sample, whichever strategy drew it, contributes f / (nb * pb + ne * pe), without ρ.
vec3 mis_brdf_term(Surface s, vec2 u, float nb, float ne) {
    vec3 w = brdf_direction(s, u);
    float pb = max(0.0, dot(s.normal, w)) * INV_PI;
    if (pb <= 0.0) return vec3(0.0);
    return env_radiance(w) * visibility(s, w) * (pb / (nb * pb + ne * env_pdf(w)));
}

vec3 mis_env_term(Surface s, vec2 u, float nb, float ne) {
    float pe;
    vec3 w = env_sample(u, pe);
    float pb = max(0.0, dot(s.normal, w)) * INV_PI;
    if (pb <= 0.0 || pe <= 0.0) return vec3(0.0);
    return env_radiance(w) * visibility(s, w) * (pb / (nb * pb + ne * pe));
}

// `mis`: ceil(M/2) cosine and floor(M/2) environment samples, balance heuristic.
vec3 estimate_mis(Surface s, uvec2 pixel) {
    const int nb = (SPP + 1) / 2, ne = SPP / 2;
    uint rng_b = pass_rng(pixel, STREAM_MIS_BRDF), rng_e = pass_rng(pixel, STREAM_MIS_ENV);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < nb; ++k) sum += mis_brdf_term(s, vec2(rand01(rng_b), rand01(rng_b)), float(nb), float(ne));
    for (int k = 0; k < ne; ++k) sum += mis_env_term(s, vec2(rand01(rng_e), rand01(rng_e)), float(nb), float(ne));
    return s.albedo * sum;
}

// R2 low-discrepancy sequence (Roberts 2018) in 0.32 fixed point, so that index k is
// exact for any k; a per-pixel random shift (Cranley-Patterson) keeps it unbiased.
vec2 r2_point(uint k, uvec2 shift) {
    uvec2 x = shift + k * uvec2(3242174889u, 2447445413u);
    return vec2(x >> 8u) * (1.0 / 16777216.0);
}

// `reference`: the balance-heuristic pair on a shifted R2 sequence; pass `pass_index`
// covers pairs [pass_index * SPP/2, (pass_index + 1) * SPP/2). The shift is the same in
// every pass, so that the passes together walk one low-discrepancy sequence.
vec3 estimate_reference(Surface s, uvec2 pixel) {
    uint rng = seed_for(pixel, seed, STREAM_REFERENCE);
    uvec2 shift_brdf = uvec2(pcg_next(rng), pcg_next(rng));
    uvec2 shift_env = uvec2(pcg_next(rng), pcg_next(rng));
    const int pairs = max(1, SPP / 2);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < pairs; ++k) {
        uint index = pass_index * uint(pairs) + uint(k);
        sum += mis_brdf_term(s, r2_point(index, shift_brdf), float(pairs), float(pairs));
        sum += mis_env_term(s, r2_point(index, shift_env), float(pairs), float(pairs));
    }
    return s.albedo * sum;
}
