// `fs-product`: systematic sampling (error diffusion with a random start) along the
// serpentine of the map's blocks weighted by L times a bound of the cosine for the pixel's
// normal bin, then env's density inside the block (numpy twin: fsgl/sampling/fs_product.py,
// tables: fsgl/product_tables.py, both of which say why). The tables bound the cosine
// lobe only: a glossy pixel whose lobe is narrow or strong (product_suits) takes fs-mis's
// estimate instead, with the tables' light blocks as a third kind of sample
// (docs/conventions.md 6); a broad one keeps the product's samples, weighted by its f·cos.

// ProductTables.packed: block probabilities (from 0), then the tables at ProductTables.offsets:
// the blocks' row CDFs, their guides and the column searches', the bins' block CDFs and
// their guides (fsgl/cdf_guide.py), the light blocks, their directions, the power, each
// block's light slot.
layout(binding = UNIT_ENV_PRODUCT) uniform samplerBuffer env_product_table;  // as env_sampling.glsl's tables
float env_product(int i) { return table_entry(env_product_table, i); }
uniform ivec2 product_blocks;   // (rows, columns) of blocks
uniform int product_bins;       // normal bins a side of the octahedral square
uniform int product_row_stride; // entries of a block's row CDF
uniform int product_row_cdfs, product_row_guides, product_column_guides;  // where the tables start in env_product
uniform int product_block_cdfs, product_block_guides;
uniform int product_lights, product_light_directions, product_power, product_light_slots;

// Flat normal bin of a map-frame unit normal (fsgl.product_tables.normal_bin).
int product_normal_bin(vec3 n) {
    vec2 p = n.xz / (abs(n.x) + abs(n.y) + abs(n.z));
    if (n.y < 0.0) {
        p = (1.0 - abs(p.yx)) * mix(vec2(-1.0), vec2(1.0), greaterThanEqual(p, vec2(0.0)));
    }
    ivec2 cell = min(ivec2((p * 0.5 + 0.5) * float(product_bins)), ivec2(product_bins - 1));
    return cell.x * product_bins + cell.y;
}

// ⌊a / b⌋ for 0 <= a < 2^22, 0 < b: through float32, exact there (a + 0.5 is exact, and
// the quotient's distance from an integer, at least 0.5/b, exceeds its rounding while
// a < 8e6; a block's cell edges stay below 64 · 32768), where an integer division is a
// scalar instruction per SIMD lane on llvmpipe (without them, 0.90x the sampling time).
int floor_div(int a, int b) {
    return int((float(a) + 0.5) / float(b));
}

// A point of `block` (row-major) by env's density restricted to it: its cell row from the
// block's row CDF at `remainder`, its column from env's conditional CDF of that row
// restricted to the block's columns at `column_xi`, the point in the cell as env places it.
// Its pdf: env's solid-angle density at the point.
EnvPoint product_block_point(int block, float remainder, float column_xi) {
    ivec2 size = env_size;
    int cell_rows = size.y - 1;
    int i = floor_div(block, product_blocks.y), j = block - i * product_blocks.y;
    int k0 = floor_div(i * cell_rows, product_blocks.x), k1 = floor_div((i + 1) * cell_rows, product_blocks.x);
    int c0 = floor_div(j * size.x, product_blocks.y), c1 = floor_div((j + 1) * size.x, product_blocks.y);
    int row_offset = product_row_cdfs + block * product_row_stride, r;
    int guide_cells = int(BLOCK_GUIDE_CELLS);
    ENV_GUIDED_SEARCH(env_product, row_offset, env_product, product_row_guides + block * (guide_cells + 1),
                      guide_cells, remainder, remainder, r)
    float dv = env_remainder(remainder, env_product(row_offset + r), env_product(row_offset + r + 1));
    int row = k0 + r;
    int offset = row * (size.x + 1);
    float a = env_conditional_cdf(offset + c0), b = env_conditional_cdf(offset + c1);
    precise float x = a + column_xi * (b - a);
    int col;
    ENV_GUIDED_SEARCH(env_conditional_cdf, offset + c0, env_product,
                      product_column_guides + (row * product_blocks.y + j) * (guide_cells + 1),
                      guide_cells, column_xi, x, col)
    col += c0;
    float du = env_remainder(x, env_conditional_cdf(offset + col), env_conditional_cdf(offset + col + 1));
    return env_cell_point(row, col, dv, du);
}

#if GLOSSY_MATERIALS  // a glossy pixel: fs-mis's estimate with the light blocks' samples
#include "fs_mis_estimator.glsl"
#include "fs_mis_light_blocks.glsl"
#endif

#if GLOSSY_MATERIALS
// Whether a glossy pixel's lobe is broad and weak enough for the tables' L·cos: its GGX
// alpha at least PRODUCT_GLOSSY_MIN_ALPHA, and its specular share of samples, 1 - p_d,
// times G1(cos_o)^2 at most PRODUCT_GLOSSY_MAX_PEAK alpha^2 cos_o^2 (the lobe's peak f·cos,
// about F G1(cos_o)^2 / (4 pi alpha^2 cos_o) at the mirror direction, over the Lambertian's
// c_d cos_o / pi, bounded). The masking keeps a rough lobe seen edge-on (a silhouette of
// glTF's default roughness 1), which without it failed as cos_o went to 0.
// fsgl.sampling.fs_product.takes_product.
bool product_suits(Surface s) {
    float cos_o = s.wo_local.z;
    float masking = s.view_masking;
    return s.alpha >= PRODUCT_GLOSSY_MIN_ALPHA
        && (1.0 - s.diffuse_probability) * masking * masking <= PRODUCT_GLOSSY_MAX_PEAK * s.alpha * s.alpha * cos_o * cos_o;
}
#endif

vec3 estimate(Surface s, uvec2 pixel) {
    bool lambertian = true;
#if GLOSSY_MATERIALS
    if (s.kind != MATERIAL_DIFFUSE && !product_suits(s)) return fs_mis_estimate(s, pixel);
    lambertian = s.kind == MATERIAL_DIFFUSE;
#endif
    int blocks = product_blocks.x * product_blocks.y;
    int bin = product_normal_bin(env_world_to_local * s.normal);
    int cdf_base = product_block_cdfs + bin * (blocks + 1);
    int guide_base = product_block_guides + bin * (int(CDF_GUIDE_CELLS) + 1);
    if (!(env_product(cdf_base + blocks) > 0.0)) return vec3(0.0);  // the bin sees no light
    uint rng = pass_rng(pixel, STREAM_FS_PRODUCT);
    float start = rand01(rng);
    vec3 sum = vec3(0.0);
    for (int m = 0; m < pass_spp; ++m) {
        // Block: where the bin's CDF along the serpentine first passes (m + U)/M.
        precise float threshold = (float(m) + start) / float(pass_spp);
        int step;
        ENV_GUIDED_SEARCH(env_product, cdf_base, env_product, guide_base, int(CDF_GUIDE_CELLS), threshold, threshold, step)
        float b0 = env_product(cdf_base + step), b1 = env_product(cdf_base + step + 1);
        float remainder = env_remainder(threshold, b0, b1);
        int i = floor_div(step, product_blocks.y), jj = step - i * product_blocks.y;
        int j = (i & 1) == 1 ? product_blocks.y - 1 - jj : jj;
        int block = i * product_blocks.y + j;
        // Cell row from the threshold's remainder, column from a fresh number (env's tables).
        EnvPoint e = product_block_point(block, remainder, rand01(rng));
        vec3 w = e.w;
        float pdf = e.pdf * (b1 - b0) / env_product(block);
        float cos_w = dot(s.normal, w);
        if (cos_w > 0.0 && pdf > 0.0) {
            // The whole f·cos where the pixel is not Lambertian (the tables still bound its
            // diffuse part, and its lobe is broad); the albedo is factored out where it is.
            vec3 incoming = e.radiance * visibility(s, w);
            sum += lambertian ? incoming * (cos_w * INV_PI / pdf) : incoming * bsdf_eval(s, w) / pdf;
        }
    }
    return (lambertian ? s.color : vec3(1.0)) * sum / float(pass_spp);
}
