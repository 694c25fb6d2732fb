// Balance heuristic over nb cosine and ne environment samples (Veach 1997): every
// sample, whichever strategy drew it, contributes f / (nb * pb + ne * pe), without the
// albedo. Shared by `mis` and `reference` (numpy: brdf_terms, env_terms in fsgl/sampling/mis.py).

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
