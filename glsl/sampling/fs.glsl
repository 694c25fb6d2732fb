// `fs`, the paper's Floyd-Steinberg sampler as its text says (numpy twin: fsgl.sampling.fs):
// row-major scan, a sample where the accumulated importance is greater than I_T.

#include "diffusion.glsl"

void sample_fs() {
    grid_error_diffusion(false, 1.0);
}
