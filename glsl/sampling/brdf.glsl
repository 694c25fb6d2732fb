// `brdf`: BSDF sampling (numpy twin: fsgl/sampling/brdf.py): on a diffuse surface the
// cosine-weighted hemisphere, each sample's weight the albedo exactly; on a glossy one the
// lobe mixture of materials/bsdf.glsl.

vec3 estimate(Surface s, uvec2 pixel) {
    uint rng = pass_rng(pixel, STREAM_BRDF);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < pass_spp; ++k) {
        vec2 u = vec2(rand01(rng), rand01(rng));
        vec3 w;
        float pdf;
        vec3 weight = bsdf_sample(s, u, w, pdf);
        if (pdf > 0.0) sum += weight * env_radiance(w) * visibility(s, w);
    }
    return sum / float(pass_spp);
}
