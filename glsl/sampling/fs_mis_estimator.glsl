// The estimator of `fs-mis`, and of `fs-product` on glossy pixels: error diffusion along
// the serpentine scan with a random start (systematic sampling, unbiased) over a coarse
// grid, a uniform point in each chosen cell, combined with stratified environment samples
// by the balance heuristic (numpy twin: fsgl/sampling/fs_mis.py, which says why).
// N_g = M - k grid samples, k environment samples. Its grid lies in the primary square of
// BSDF sampling: the cosine warp's on a diffuse pixel, the lobe mixture's on a glossy one
// (fs_mis_glossy_*, docs/conventions.md 6). On a glossy pixel some of the environment
// samples may be light samples: the file that includes this one supplies them (the
// prototypes below): fs_mis.glsl none, fs_product.glsl its tables' light blocks
// (fs_mis_light_blocks.glsl, twin: fsgl/sampling/light_blocks.py).
#include "grid.glsl"
#include "systematic.glsl"

// M sizes arrays here: a sampler that includes this file compiles it (Sampler.compiles_spp).
#ifndef SPP
#error "fs_mis_estimator.glsl sizes its arrays by M: the sampler must set Sampler.compiles_spp"
#endif
const int FS_MIS_ENV = max(1, pass_spp / 2);
const int FS_MIS_GRID = pass_spp - FS_MIS_ENV;  // 0 at M = 1
// Of the k = FS_MIS_ENV environment samples, fs_mis_lights are light samples and
// fs_mis_map come from env's density over the whole map; set per pixel by fs_mis_estimate.
int fs_mis_lights, fs_mis_map;

// The light samples of a glossy pixel, from the includer: how many of the k environment
// samples they take (called once per pixel, first), their density at an EnvPoint,
// and the sum of their terms (fs_mis_glossy_term).
int fs_mis_light_begin(Surface s, float grid_total);
float fs_mis_light_density(EnvPoint e);
vec3 fs_mis_light_samples(Surface s, uvec2 pixel, float total);

// The scan's cells: FS_MIS_SCAN_CELL x FS_MIS_SCAN_CELL cells of the paper's grid each (fs_mis.scan_grid).
const int FS_MIS_R1 = max(1, GRID_R1 / int(FS_MIS_SCAN_CELL));
const int FS_MIS_R2 = max(1, GRID_R2 / int(FS_MIS_SCAN_CELL));
const int FS_MIS_CELLS = FS_MIS_R1 * FS_MIS_R2;
const vec2 FS_MIS_CELL = vec2(1.0 / float(FS_MIS_R1), 1.0 / float(FS_MIS_R2));
// FS_MIS_CLAMP, FS_MIS_GLOSSY_FLOOR (fsgl/shared_constants.py): a cell's importance is at
// most FS_MIS_CLAMP times the mean; a glossy pixel's cells all get FS_MIS_GLOSSY_FLOOR times
// the mean on top, a defensive share of plain BSDF sampling, for the directions the centres
// misjudge -- an occluder in front of the light, a small light between two centres.

float fs_mis_cell_importance[FS_MIS_CELLS];

vec2 fs_mis_cell_corner(int cell) {
    int i1 = cell / FS_MIS_R2;
    return vec2(float(i1), float(cell - i1 * FS_MIS_R2)) * FS_MIS_CELL;
}

// A sample's term: Lenv v times its weight, the shadow ray traced only where the weight is
// not 0. The one ray of either material kind's term: llvmpipe runs both sides of an if for
// every SIMD lane, so a ray of each kind's own would cost every pixel two traversals' setup.
vec3 fs_mis_shadowed(Surface s, EnvPoint e, vec3 weight) {
    return max(weight.r, max(weight.g, weight.b)) > 0.0 ? e.radiance * visibility(s, e.w) * weight : vec3(0.0);
}

// A diffuse pixel's weight for direction e.w: cos/pi / (N_g p_g + k p_e), p_g the grid's
// density there, that of its cell (of `importance`) with a uniform point in it.
float fs_mis_diffuse_weight(Surface s, EnvPoint e, float importance, float total) {
    float cos_w = dot(s.normal, e.w);
    if (cos_w <= 0.0) return 0.0;
    float pg = total > 0.0 ? float(FS_MIS_CELLS) * importance / total * cos_w * INV_PI : 0.0;
    float denominator = float(FS_MIS_GRID) * pg + float(fs_mis_map) * e.pdf;
    return denominator > 0.0 ? cos_w * INV_PI / denominator : 0.0;
}

// Primary sample-space coordinates of direction w (the cosine warp inverted).
vec2 fs_mis_primary(Surface s, vec3 w) {
    float z = dot(s.normal, w);
    float u2 = atan(dot(s.bitangent, w), dot(s.tangent, w)) / TWO_PI;
    return vec2(clamp(1.0 - z * z, 0.0, 1.0), u2 < 0.0 ? u2 + 1.0 : u2);
}

int fs_mis_cell_of(vec2 u) {
    return min(int(u.x * float(FS_MIS_R1)), FS_MIS_R1 - 1) * FS_MIS_R2 + min(int(u.y * float(FS_MIS_R2)), FS_MIS_R2 - 1);
}

// The pixel's shading frame (tangent, bitangent, normal) in the map's frame: turns a
// shading-frame direction into the map's, its transpose a map direction into the shading frame.
mat3 fs_mis_frame_in_map(Surface s) {
    return env_world_to_local * mat3(s.tangent, s.bitangent, s.normal);
}

int fs_mis_scan_cell(int step) {
    int i1 = step / FS_MIS_R2, j = step - i1 * FS_MIS_R2;
    return i1 * FS_MIS_R2 + ((i1 & 1) == 1 ? FS_MIS_R2 - 1 - j : j);
}

// I of every cell (its centre's direction, the cosine warp of docs/conventions.md 6) into
// fs_mis_cell_importance, and their sum, added row-major. The pixel's frame is turned into
// the map's once, and the warp's trigonometry is done per row and per column, not per cell.
float fs_mis_scan_importance(Surface s) {
    mat3 frame_in_map = fs_mis_frame_in_map(s);
    vec2 azimuth[FS_MIS_R2];  // (cos, sin) of each column's centre
    for (int i2 = 0; i2 < FS_MIS_R2; ++i2) {
        float phi = TWO_PI * ((float(i2) + 0.5) * FS_MIS_CELL.y);
        azimuth[i2] = vec2(cos(phi), sin(phi));
    }
    precise float total = 0.0;
    for (int i1 = 0; i1 < FS_MIS_R1; ++i1) {
        float u1 = (float(i1) + 0.5) * FS_MIS_CELL.x;
        float r = sqrt(u1), z = sqrt(max(0.0, 1.0 - u1));
        for (int i2 = 0; i2 < FS_MIS_R2; ++i2) {
            int cell = i1 * FS_MIS_R2 + i2;
            vec3 centre = frame_in_map * vec3(r * azimuth[i2], z);
            fs_mis_cell_importance[cell] = luminance(env_importance_texel(centre) * s.color);
            total = total + fs_mis_cell_importance[cell];
        }
    }
    return total;
}

#if GLOSSY_MATERIALS

// A glossy pixel's I per cell: the map at its centre's direction of BSDF sampling, times its
// weight f·cos/pdf (bsdf_sample's at the centre). The map itself, not the box-averaged
// importance map of a diffuse pixel: a glossy lobe is narrower than the box
// (docs/tried/glossy.md: 0.34x mis's error against 0.43x on the night map). Row by row: a
// row's cells share their lobe and radius, and a column's azimuth is the same in every row
// and for both lobes, turned by one column's angle from the last rather than recomputed.
float fs_mis_glossy_scan_importance(Surface s) {
    mat3 frame_in_map = fs_mis_frame_in_map(s);
    const float turn = TWO_PI * FS_MIS_CELL.y;
    const vec2 first = vec2(cos(0.5 * turn), sin(0.5 * turn));  // the first column's centre
    const mat2 next_column = mat2(cos(turn), sin(turn), -sin(turn), cos(turn));
    precise float total = 0.0;
    for (int i1 = 0; i1 < FS_MIS_R1; ++i1) {
        float v1;
        bool diffuse = bsdf_lobe_of(s, (float(i1) + 0.5) * FS_MIS_CELL.x, v1);
        float r = sqrt(v1), z = sqrt(max(0.0, 1.0 - v1));
        vec2 azimuth = first;
        for (int i2 = 0; i2 < FS_MIS_R2; ++i2) {
            vec3 local = bsdf_glossy_direction_local(s, diffuse, r * azimuth, z);
            float pdf;
            vec3 f = bsdf_glossy_eval_local(s, local, pdf);
            float importance = pdf > 0.0 ? luminance(env_lookup_uv(env_direction_to_uv(normalize(frame_in_map * local))) * f) / pdf : 0.0;
            fs_mis_cell_importance[i1 * FS_MIS_R2 + i2] = importance;
            total = total + importance;
            azimuth = next_column * azimuth;
        }
    }
    return total;
}

// A glossy pixel's weight for direction e.w: f·cos / (N_g p_g + k p_e + n p_l), p_g the
// sum of the grid's density at each lobe's preimage of e.w (bsdf_preimages).
vec3 fs_mis_glossy_weight(Surface s, EnvPoint e, float total) {
    vec3 w = e.w;
    float pe = e.pdf;
    vec3 f = bsdf_eval(s, w);
    if (max(f.r, max(f.g, f.b)) <= 0.0) return vec3(0.0);
    vec2 u_diffuse, u_glossy;
    float diffuse_density, glossy_density;
    bsdf_preimages(s, w, u_diffuse, diffuse_density, u_glossy, glossy_density);
    float pg = total > 0.0 ? float(FS_MIS_CELLS) / total
        * (fs_mis_cell_importance[fs_mis_cell_of(u_diffuse)] * diffuse_density
           + fs_mis_cell_importance[fs_mis_cell_of(u_glossy)] * glossy_density) : 0.0;
    float denominator = float(FS_MIS_GRID) * pg + float(fs_mis_map) * pe
                      + float(fs_mis_lights) * fs_mis_light_density(e);
    return denominator > 0.0 ? f / denominator : vec3(0.0);
}

// A light sample's term (fs_mis_light_blocks.glsl).
vec3 fs_mis_glossy_term(Surface s, EnvPoint e, float total) {
    return fs_mis_shadowed(s, e, fs_mis_glossy_weight(s, e, total));
}
#endif

// A grid or environment sample's weight at e, whichever kind the pixel is (a diffuse
// pixel's without its albedo: fs_mis_estimate multiplies the sum by it); `cell`: e's cell
// of the grid (diffuse pixels).
vec3 fs_mis_weight(Surface s, EnvPoint e, int cell, float total) {
#if GLOSSY_MATERIALS
    if (s.kind != MATERIAL_DIFFUSE) return fs_mis_glossy_weight(s, e, total);
#endif
    return vec3(fs_mis_diffuse_weight(s, e, fs_mis_cell_importance[cell], total));
}

// A grid sample: a uniform point of `cell` (two rand01 of rng) through BSDF sampling (the
// cosine warp on a diffuse pixel); one lookup and one shadow ray for either kind.
vec3 fs_mis_sample_term(Surface s, int cell, float total, inout uint rng) {
    float xi1 = rand01(rng);
    float xi2 = rand01(rng);
    vec3 w;
    float pdf;
    bsdf_sample(s, fs_mis_cell_corner(cell) + FS_MIS_CELL * vec2(xi1, xi2), w, pdf);
    EnvPoint e = env_at(w);
    return fs_mis_shadowed(s, e, pdf > 0.0 ? fs_mis_weight(s, e, cell, total) : vec3(0.0));
}

// An environment sample's term.
vec3 fs_mis_env_term(Surface s, EnvPoint e, float total) {
    return fs_mis_shadowed(s, e, fs_mis_weight(s, e, fs_mis_cell_of(fs_mis_primary(s, e.w)), total));
}

// fs-mis's estimate for any pixel (also fs-product's on glossy pixels).
vec3 fs_mis_estimate(Surface s, uvec2 pixel) {
#if GLOSSY_MATERIALS
    bool glossy = s.kind != MATERIAL_DIFFUSE;
    precise float total = glossy ? fs_mis_glossy_scan_importance(s) : fs_mis_scan_importance(s);
    fs_mis_lights = fs_mis_light_begin(s, total);
#else
    const bool glossy = false;
    precise float total = fs_mis_scan_importance(s);
    fs_mis_lights = 0;
#endif
    fs_mis_map = FS_MIS_ENV - fs_mis_lights;
    float ceiling = FS_MIS_CLAMP * total / float(FS_MIS_CELLS);
    float floor_share = glossy ? FS_MIS_GLOSSY_FLOOR * total / float(FS_MIS_CELLS) : 0.0;
    total = 0.0;  // S of the clamped importance
    for (int step = 0; step < FS_MIS_CELLS; ++step) {
        int cell = fs_mis_scan_cell(step);
        fs_mis_cell_importance[cell] = min(fs_mis_cell_importance[cell], ceiling) + floor_share;
        total = total + fs_mis_cell_importance[cell];
    }
    uint rng = pass_rng(pixel, STREAM_FS_MIS_GRID);
    float start = rand01(rng);
    vec3 sum = vec3(0.0);
    if (total > 0.0) {
        // Choose the cells first, then sample them in one loop that every pixel runs in
        // step: a sample taken inside the scan runs once per distinct scan step of the
        // pixels that share a SIMD batch (llvmpipe: 8 lanes), ~5x the work.
        int chosen[max(1, FS_MIS_GRID)];  // GLSL has no empty arrays
        int m = 0, last = 0;
        precise float running = 0.0;
        for (int step = 0; step < FS_MIS_CELLS; ++step) {
            int cell = fs_mis_scan_cell(step);
            running = running + fs_mis_cell_importance[cell];
            if (fs_mis_cell_importance[cell] > 0.0) last = cell;
            precise float reached = running * float(FS_MIS_GRID);  // sample m where C·N_g first exceeds (m + U)·S
            for (int next = systematic_next(m, FS_MIS_GRID, start, total, reached); m < next; ++m) {
                chosen[m] = cell;
            }
        }
        for (; m < FS_MIS_GRID; ++m) {  // a threshold rounded past the end: the last cell
            chosen[m] = last;
        }
        for (int i = 0; i < FS_MIS_GRID; ++i) {
            sum += fs_mis_sample_term(s, chosen[i], total, rng);
        }
    }
    uint rng_env = pass_rng(pixel, STREAM_FS_MIS_ENV);
    vec2 shift = vec2(rand01(rng_env), rand01(rng_env));
    // Taken in the order of their rows, from the point whose k/n + shift.y first passes 1:
    // the same points, but a pixel's i-th then lies in about the rows of its neighbours' i-th,
    // and their shadow rays run together in the SIMD lanes (as mis's sorted samples do).
    int first = int(ceil(float(fs_mis_map) * (1.0 - shift.y)));
    for (int i = 0; i < fs_mis_map; ++i) {
        int k = first + i;
        k -= k >= fs_mis_map ? fs_mis_map : 0;
        // Hammersley points shifted by one random offset (Cranley-Patterson): each point is
        // uniform, so unbiased, and together they stratify the map's rows: a sun gets its
        // share of the k samples, give or take one, not a binomial count.
        vec2 xi = fract(vec2(float(bitfieldReverse(uint(k))) * INV_2_32, float(k) / float(fs_mis_map)) + shift);
        sum += fs_mis_env_term(s, env_sample(xi), total);
    }
#if GLOSSY_MATERIALS
    sum += fs_mis_light_samples(s, pixel, total);
#endif
    return glossy ? sum : s.color * sum;
}
