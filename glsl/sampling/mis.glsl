// `mis`: ceil(M/2) BSDF and floor(M/2) environment samples, balance heuristic
// (numpy twin: fsgl/sampling/mis.py).
#include "mis_terms.glsl"

vec3 estimate(Surface s, uvec2 pixel) {
    return mis_estimate(s, pixel);
}
