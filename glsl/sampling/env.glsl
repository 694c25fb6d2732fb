// `env`: environment importance sampling over the whole map, luminance x sin(theta)
// (numpy twin: fsgl/sampling/env.py; tables: glsl/lighting/env_sampling.glsl).

vec3 estimate(Surface s, uvec2 pixel) {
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
