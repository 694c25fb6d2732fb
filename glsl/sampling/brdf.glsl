// `brdf`: cosine-weighted hemisphere sampling (numpy twin: fsgl/sampling/brdf.py);
// each sample's weight is the albedo exactly.

vec3 estimate(Surface s, uvec2 pixel) {
    uint rng = pass_rng(pixel, STREAM_BRDF);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < SPP; ++k) {
        vec2 u = vec2(rand01(rng), rand01(rng));
        vec3 w = brdf_direction(s, u);
        sum += env_radiance(w) * visibility(s, w);
    }
    return s.albedo * sum / float(SPP);
}
