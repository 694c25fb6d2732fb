// Balance heuristic over nb BSDF and ne environment samples (Veach 1997): every sample,
// whichever strategy drew it, contributes f·cos·Lenv·v / (nb * pb + ne * pe). Shared by
// `mis`, `reference` and the glossy pixels of `fs-mis` and `fs-product` (numpy:
// brdf_terms, env_terms in fsgl/sampling/mis.py).

vec3 mis_brdf_term(Surface s, vec2 u, float nb, float ne) {
    vec3 w;
    float pb;
    vec3 weight = bsdf_sample(s, u, w, pb);
    if (pb <= 0.0) return vec3(0.0);
    return weight * env_radiance(w) * (visibility(s, w) * pb / (nb * pb + ne * env_pdf(w)));
}

vec3 mis_env_term(Surface s, vec2 u, float nb, float ne) {
    float pe;
    vec3 w = env_sample(u, pe);
    float pb = bsdf_pdf(s, w);
    if (pb <= 0.0 || pe <= 0.0) return vec3(0.0);
    return bsdf_eval(s, w) * env_radiance(w) * (visibility(s, w) / (nb * pb + ne * pe));
}

// `mis`'s estimate: ceil(M/2) BSDF and floor(M/2) environment samples.
vec3 mis_estimate(Surface s, uvec2 pixel) {
    int nb = (pass_spp + 1) / 2, ne = pass_spp / 2;
    uint rng_b = pass_rng(pixel, STREAM_MIS_BRDF), rng_e = pass_rng(pixel, STREAM_MIS_ENV);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < nb; ++k) sum += mis_brdf_term(s, vec2(rand01(rng_b), rand01(rng_b)), float(nb), float(ne));
    for (int k = 0; k < ne; ++k) sum += mis_env_term(s, vec2(rand01(rng_e), rand01(rng_e)), float(nb), float(ne));
    return sum;
}
