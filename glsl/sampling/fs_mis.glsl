// `fs-mis` (numpy twin: fsgl/sampling/fs_mis.py): fs_mis_estimator.glsl's estimate.
#include "fs_mis_estimator.glsl"

vec3 estimate(Surface s, uvec2 pixel) {
    return fs_mis_estimate(s, pixel);
}
