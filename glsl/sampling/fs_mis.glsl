// `fs-mis` (numpy twin: fsgl/sampling/fs_mis.py): fs_mis_estimator.glsl's estimate, with
// no light samples: every environment sample comes from env's density over the whole map.
#include "fs_mis_estimator.glsl"

int fs_mis_light_begin(Surface s, float grid_total) { return 0; }
float fs_mis_light_density(EnvPoint e) { return 0.0; }
vec3 fs_mis_light_samples(Surface s, uvec2 pixel, float total) { return vec3(0.0); }

vec3 estimate(Surface s, uvec2 pixel) {
    return fs_mis_estimate(s, pixel);
}
