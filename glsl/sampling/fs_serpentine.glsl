// `fs-serpentine`, the authors' GPU variant (numpy twin: fsgl/sampling/fs_serpentine.py):
// serpentine scan with mirrored weights, a sample where the accumulator exceeds I_T/2.

#include "diffusion.glsl"

void select_cells(inout uint rng) {  // deterministic: rng is not used
    grid_error_diffusion(true, 0.5);
}
