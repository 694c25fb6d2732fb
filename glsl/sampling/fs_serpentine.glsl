// `fs-serpentine`, the authors' GPU variant (numpy twin: fsgl.sampling.fs_serpentine):
// serpentine scan with mirrored weights, a sample where the accumulator exceeds I_T/2.

#include "diffusion.glsl"

void sample_fs_serpentine() {
    grid_error_diffusion(true, 0.5);
}
