// `dither`, random dithering (numpy twin: fsgl/sampling/dither.py): each cell is taken
// with probability p = min(1, M I / S) and weighted 1 / (N p). One rand01 per cell in
// row-major order, for every cell; u < p is tested as u*S < M*I (no division).

#include "grid.glsl"
#include "../common/random.glsl"

void select_cells(inout uint rng) {
    float total = grid_total();
    float spp = float(pass_spp);
    float certain_weight = 1.0 / float(GRID_N);
    float scale = float(pass_spp * GRID_N);
    for (int cell = 0; cell < GRID_N; ++cell) {
        precise float u_total = rand01(rng) * total;
        precise float scaled = spp * grid_importance[cell];
        bool certain = scaled >= total;
        if (grid_importance[cell] > 0.0 && (certain || u_total < scaled)) {
            grid_take(cell, certain ? certain_weight : total / (scale * grid_importance[cell]));
        }
    }
}
