// Shared state of the grid samplers (numpy twin: fsgl/sampling/grid.py).
//
// Contract with the caller (e.g. the lighting pass):
//   - compile-time defines GRID_R1, GRID_R2 (grid resolution along u1, u2); M is pass_spp
//     (pass_spp.glsl: a uniform, or the define SPP);
//   - fill grid_importance[] (row-major, cell i1*GRID_R2 + i2, centre ((i1+.5)/R1, (i2+.5)/R2))
//     with I >= 0, then call the sampler's select_cells(rng);
//   - define grid_take() (prototype below): the sampler calls it once per chosen sample,
//     with weight w such that sum w * F(cell) estimates (1/N) sum_cells F.
// Float operations that decide which cells are chosen are `precise` (no FMA contraction,
// no reassociation) and avoid division, so every driver reproduces numpy bit for bit.

#if !defined(GRID_R1) || !defined(GRID_R2)
#error "the grid samplers need #defines GRID_R1 and GRID_R2"
#endif
#include "pass_spp.glsl"

const int GRID_N = GRID_R1 * GRID_R2;

float grid_importance[GRID_N];  // input: filled by the caller
float grid_scratch[GRID_N];     // diffusion accumulators (fs*), the CDF (resample)

void grid_take(int cell, float weight);  // defined by the caller

// S = sum of I, added row-major one cell after the other (numpy: grid_totals).
float grid_total() {
    precise float total = 0.0;
    for (int i = 0; i < GRID_N; ++i) {
        total = total + grid_importance[i];
    }
    return total;
}
