// Balance heuristic over nb BSDF and ne environment samples (Veach 1997): every sample,
// whichever strategy drew it, contributes f·cos·Lenv·v / (nb * pb + ne * pe). Shared by
// `mis`, `reference` and the glossy pixels of `fs-mis` and `fs-product` (numpy:
// brdf_terms, env_terms in fsgl/sampling/mis.py).

vec3 mis_brdf_term(Surface s, vec2 u, float nb, float ne) {
    vec3 w;
    float pb;
    vec3 weight = bsdf_sample(s, u, w, pb);
    if (pb <= 0.0) return vec3(0.0);
    EnvPoint e = env_at(w);
    return weight * e.radiance * (visibility(s, w) * pb / (nb * pb + ne * e.pdf));
}

vec3 mis_env_term(Surface s, vec2 u, float nb, float ne) {
    EnvPoint e = env_sample(u);
    float pb = bsdf_pdf(s, e.w);
    if (pb <= 0.0 || e.pdf <= 0.0) return vec3(0.0);
    return bsdf_eval(s, e.w) * e.radiance * (visibility(s, e.w) / (nb * pb + ne * e.pdf));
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
