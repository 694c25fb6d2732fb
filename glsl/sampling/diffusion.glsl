// The error-diffusion scan behind `fs` and `fs-serpentine`
// (numpy twin: fsgl/sampling/diffusion.py, kernel in fsgl/sampling/kernel.py).
//
// Runs on M*I with threshold S = sum(I) = M*I_T, so deciding needs no division.
// A cell is taken where its original I > 0 and its accumulator > level_fraction * S;
// then S is subtracted and the remainder goes to the unvisited neighbours with the
// paper's weights 3/8 (ahead), 3/8 (below), 2/8 (below-ahead), or 1 when only one of
// them exists (the border renormalisation). Chosen cells are marked in a bitmask and
// handed to grid_take() afterwards, because their weight S / (K N I) needs the count K.

#include "grid.glsl"

const int GRID_WORDS = (GRID_N + 31) / 32;
uint grid_chosen[GRID_WORDS];

void grid_add(int cell, float share) {
    precise float sum = grid_scratch[cell] + share;
    grid_scratch[cell] = sum;
}

// Hand `rem` on from cell (i1, i2); `ahead` is the scan direction along the row (+1/-1).
void grid_diffuse(int cell, int i1, int i2, int ahead, float rem) {
    bool has_ahead = ahead > 0 ? i2 + 1 < GRID_R2 : i2 > 0;
    bool has_below = i1 + 1 < GRID_R1;
    if (has_ahead && has_below) {
        precise float side = rem * 0.375;
        precise float diagonal = rem * 0.25;
        grid_add(cell + ahead, side);
        grid_add(cell + GRID_R2, side);
        grid_add(cell + GRID_R2 + ahead, diagonal);
    } else if (has_ahead) {
        grid_add(cell + ahead, rem);
    } else if (has_below) {
        grid_add(cell + GRID_R2, rem);
    }  // else: the scan's last cell, its remainder is lost
}

// Call grid_take(cell, S / (K N I)) for the marked cells, in ascending cell order.
void grid_emit_chosen(float total, int count) {
    if (count == 0) {
        return;
    }
    float scale = float(count * GRID_N);
    for (int word = 0; word < GRID_WORDS; ++word) {
        uint bits = grid_chosen[word];
        while (bits != 0u) {
            int cell = word * 32 + findLSB(bits);
            bits &= bits - 1u;
            grid_take(cell, total / (scale * grid_importance[cell]));
        }
    }
}

void grid_error_diffusion(bool serpentine, float level_fraction) {
    float total = grid_total();
    precise float level = total * level_fraction;
    float spp = float(pass_spp);
    for (int i = 0; i < GRID_N; ++i) {
        precise float scaled = spp * grid_importance[i];
        grid_scratch[i] = scaled;
    }
    for (int w = 0; w < GRID_WORDS; ++w) {
        grid_chosen[w] = 0u;
    }
    int count = 0;
    float best_value = -1.0 / 0.0;  // the fullest cell seen (numpy: diffusion_scan)
    int best_cell = 0;
    for (int i1 = 0; i1 < GRID_R1; ++i1) {
        bool backwards = serpentine && (i1 & 1) == 1;
        int ahead = backwards ? -1 : 1;
        for (int j = 0; j < GRID_R2; ++j) {
            int i2 = backwards ? GRID_R2 - 1 - j : j;
            int cell = i1 * GRID_R2 + i2;
            precise float rem = grid_scratch[cell];
            if (grid_importance[cell] > 0.0 && rem > best_value) {
                best_value = rem;
                best_cell = cell;
            }
            if (grid_importance[cell] > 0.0 && rem > level) {
                rem = rem - total;
                grid_chosen[cell >> 5] |= 1u << uint(cell & 31);
                ++count;
            }
            grid_diffuse(cell, i1, i2, ahead, rem);
        }
    }
    // A scan that took nothing (M = 1: the accumulator reaches I_T at best) takes its
    // fullest cell, so that the estimate stays exact for F proportional to I.
    if (count == 0 && total > 0.0) {
        grid_chosen[best_cell >> 5] |= 1u << uint(best_cell & 31);
        count = 1;
    }
    grid_emit_chosen(total, count);
}
