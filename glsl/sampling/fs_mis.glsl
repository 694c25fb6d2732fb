// `fs-mis`: error diffusion along the serpentine scan with a random start (systematic
// sampling, unbiased), jittered in the chosen cells, combined with environment samples
// by the balance heuristic (numpy twin: fsgl/sampling/fs_mis.py, which says why).
// N_g = SPP - k grid samples, k = max(1, SPP / 2) environment samples.
#include "grid.glsl"

const int FS_MIS_ENV = max(1, SPP / 2);
const int FS_MIS_GRID = SPP - FS_MIS_ENV;

// Lenv v cos/pi / (N_g p_g + k p_e) for direction w in a cell of importance `importance`.
vec3 fs_mis_term(Surface s, vec3 w, float importance, float total, float pe) {
    float cos_w = dot(s.normal, w);
    if (cos_w <= 0.0) return vec3(0.0);
    float pg = total > 0.0 ? float(GRID_N) * importance / total * cos_w * INV_PI : 0.0;
    float denominator = float(FS_MIS_GRID) * pg + float(FS_MIS_ENV) * pe;
    if (!(denominator > 0.0)) return vec3(0.0);
    return env_radiance(w) * visibility(s, w) * (cos_w * INV_PI / denominator);
}

// The grid cell whose primary-sample cell holds direction w (the cosine warp inverted).
int fs_mis_cell_of(Surface s, vec3 w) {
    float z = dot(s.normal, w);
    float u1 = clamp(1.0 - z * z, 0.0, 1.0);
    float u2 = atan(dot(s.bitangent, w), dot(s.tangent, w)) / TWO_PI;
    u2 = u2 < 0.0 ? u2 + 1.0 : u2;
    return min(int(u1 * float(GRID_R1)), GRID_R1 - 1) * GRID_R2 + min(int(u2 * float(GRID_R2)), GRID_R2 - 1);
}

// A grid sample in `cell`, jittered by two rand01 of rng.
vec3 fs_mis_grid_sample(Surface s, int cell, float total, inout uint rng) {
    int i1 = cell / GRID_R2, i2 = cell - i1 * GRID_R2;
    float xi1 = rand01(rng);
    float xi2 = rand01(rng);
    vec3 w = brdf_direction(s, vec2((float(i1) + xi1) / float(GRID_R1), (float(i2) + xi2) / float(GRID_R2)));
    return fs_mis_term(s, w, grid_importance[cell], total, env_pdf(w));
}

int fs_mis_scan_cell(int step) {
    int i1 = step / GRID_R2, j = step - i1 * GRID_R2;
    return i1 * GRID_R2 + ((i1 & 1) == 1 ? GRID_R2 - 1 - j : j);
}

vec3 estimate(Surface s, uvec2 pixel) {
    for (int cell = 0; cell < GRID_N; ++cell) {
        int i1 = cell / GRID_R2, i2 = cell - i1 * GRID_R2;
        vec2 u = vec2((float(i1) + 0.5) / float(GRID_R1), (float(i2) + 0.5) / float(GRID_R2));
        grid_importance[cell] = luminance(env_blurred_radiance(brdf_direction(s, u)) * s.albedo);
    }
    precise float total = 0.0;  // S, in scan order
    for (int step = 0; step < GRID_N; ++step) {
        total = total + grid_importance[fs_mis_scan_cell(step)];
    }
    uint rng = pass_rng(pixel, STREAM_FS_MIS_GRID);
    float start = rand01(rng);
    vec3 sum = vec3(0.0);
    if (total > 0.0) {
        int m = 0, last = 0;
        precise float running = 0.0;
        for (int step = 0; step < GRID_N; ++step) {
            int cell = fs_mis_scan_cell(step);
            running = running + grid_importance[cell];
            if (grid_importance[cell] > 0.0) last = cell;
            precise float reached = running * float(FS_MIS_GRID);
            for (; m < FS_MIS_GRID; ++m) {  // sample m where C·N_g first exceeds (m + U)·S
                precise float threshold = (float(m) + start) * total;
                if (!(threshold < reached)) break;
                sum += fs_mis_grid_sample(s, cell, total, rng);
            }
        }
        for (; m < FS_MIS_GRID; ++m) {  // a threshold rounded past the end: the last cell
            sum += fs_mis_grid_sample(s, last, total, rng);
        }
    }
    uint rng_env = pass_rng(pixel, STREAM_FS_MIS_ENV);
    for (int k = 0; k < FS_MIS_ENV; ++k) {
        vec2 u = vec2(rand01(rng_env), rand01(rng_env));
        float pe;
        vec3 w = env_sample(u, pe);
        sum += fs_mis_term(s, w, grid_importance[fs_mis_cell_of(s, w)], total, pe);
    }
    return s.albedo * sum;
}
