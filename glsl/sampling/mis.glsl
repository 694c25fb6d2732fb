// `mis`: ceil(M/2) cosine and floor(M/2) environment samples, balance heuristic
// (numpy twin: fsgl/sampling/mis.py).
#include "mis_terms.glsl"

vec3 estimate(Surface s, uvec2 pixel) {
    const int nb = (SPP + 1) / 2, ne = SPP / 2;
    uint rng_b = pass_rng(pixel, STREAM_MIS_BRDF), rng_e = pass_rng(pixel, STREAM_MIS_ENV);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < nb; ++k) sum += mis_brdf_term(s, vec2(rand01(rng_b), rand01(rng_b)), float(nb), float(ne));
    for (int k = 0; k < ne; ++k) sum += mis_env_term(s, vec2(rand01(rng_e), rand01(rng_e)), float(nb), float(ne));
    return s.albedo * sum;
}
