// `resample`, importance resampling (numpy twin: fsgl/sampling/resample.py): M draws with
// replacement, cell i with probability I_i / S, weight S / (N M I_i). Always draws M
// rand01 (also for an all-zero grid, which takes nothing).

#include "grid.glsl"
#include "../common/random.glsl"

void select_cells(inout uint rng) {
    // CDF in grid_scratch, summed in the same order as grid_total().
    precise float total = 0.0;
    for (int i = 0; i < GRID_N; ++i) {
        total = total + grid_importance[i];
        grid_scratch[i] = total;
    }
    // Largest float below S: u*S may round up to S, and no CDF entry exceeds S.
    float below_total = uintBitsToFloat(floatBitsToUint(total) - 1u);
    float scale = float(pass_spp * GRID_N);
    for (int m = 0; m < pass_spp; ++m) {
        precise float x = rand01(rng) * total;
        if (!(total > 0.0)) {
            continue;
        }
        x = min(x, below_total);
        int lo = 0;
        int hi = GRID_N - 1;
        while (lo < hi) {  // first cell whose CDF exceeds x: its I > 0
            int mid = (lo + hi) / 2;
            if (grid_scratch[mid] > x) {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        grid_take(lo, total / (scale * grid_importance[lo]));
    }
}
