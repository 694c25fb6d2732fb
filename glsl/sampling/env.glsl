// `env`: environment importance sampling over the whole map, luminance x sin(theta)
// (numpy twin: fsgl/sampling/env.py; tables: glsl/lighting/env_sampling.glsl).

vec3 estimate(Surface s, uvec2 pixel) {
    uint rng = pass_rng(pixel, STREAM_ENV);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < pass_spp; ++k) {
        vec2 u = vec2(rand01(rng), rand01(rng));
        EnvPoint e = env_sample(u);
        if (e.pdf > 0.0) sum += bsdf_eval(s, e.w) * e.radiance * (visibility(s, e.w) / e.pdf);
    }
    return sum / float(pass_spp);
}
