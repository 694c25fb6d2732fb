// `fs`, the paper's Floyd-Steinberg sampler as its text says (numpy twin: fsgl/sampling/fs.py):
// row-major scan, a sample where the accumulated importance is greater than I_T.

#include "diffusion.glsl"

void select_cells(inout uint rng) {  // deterministic: rng is not used
    grid_error_diffusion(false, 1.0);
}
