// fs-product's light-block samples on a glossy pixel (numpy twin:
// fsgl/sampling/light_blocks.py, which says why): the map's most probable blocks, weighted
// by the lobe at their light, take a share of fs-mis's environment samples. Included by
// fs_product.glsl after fs_mis_estimator.glsl, whose light-sample prototypes it defines;
// glossy programs only (GLOSSY_MATERIALS).

// The light blocks of fs-product's tables (fsgl.product_tables, at product_lights in
// env_product): block indices ascending, then (at product_light_directions) their light's
// directions in the map's frame; at most PRODUCT_LIGHT_BLOCKS of them. Each is weighted by
// its probability under env times the lobe there, luminance(f·cos).
float fs_mis_light_weight[PRODUCT_LIGHT_BLOCKS];
float fs_mis_light_total;

int fs_mis_light_blocks() {
    return product_light_directions - product_lights;  // one index each
}

// The blocks' weights into fs_mis_light_weight and their sum, added in order, into
// fs_mis_light_total; then how many of the k environment samples go to the light blocks:
// half of k times the share of the pixel's light that they hold, estimated as the map's
// power times their weight over the grid's mean importance (LightBlocks.samples in
// fsgl/sampling/light_blocks.py); at most k - 1. A pixel that no light block shines on
// keeps all k for the whole map.
int fs_mis_light_begin(Surface s, float grid_total) {
    int base = product_lights, count = fs_mis_light_blocks();
    mat3 map_to_local = transpose(fs_mis_frame_in_map(s));  // to the glossy lobe's frame
    precise float total = 0.0;
    for (int i = 0; i < count; ++i) {
        int block = int(env_product(base + i));
        int d = product_light_directions + 3 * i;
        float unused_pdf;
        vec3 f = bsdf_glossy_eval_local(s, map_to_local * vec3(env_product(d), env_product(d + 1), env_product(d + 2)),
                                        unused_pdf);
        fs_mis_light_weight[i] = env_product(block) * luminance(f);
        total = total + fs_mis_light_weight[i];
    }
    fs_mis_light_total = total;
    float power = env_product(product_power);
    precise float share = grid_total > 0.0 ? power * fs_mis_light_total / (grid_total / float(FS_MIS_CELLS)) : 0.0;
    precise float half_share = 0.5 * float(FS_MIS_ENV) * clamp(share, 0.0, 1.0);
    return min(int(floor(half_share + 0.5)), FS_MIS_ENV - 1);
}

// The block (row-major) of map coordinates uv: its interpolation cell's, as env_cell_point
// places points (x = u·W − 0.5, y = v·(H − 1)).
int fs_mis_block_of(vec2 uv) {
    ivec2 size = env_size;
    int cell_rows = size.y - 1;
    int row = clamp(int(uv.y * float(cell_rows)), 0, cell_rows - 1);
    int col = int(floor(uv.x * float(size.x) - 0.5));
    col = col < 0 ? col + size.x : min(col, size.x - 1);
    // The block whose first row (column) is the last one at or before the cell's (floor_div:
    // the dividends stay below 2^22, rows and columns times blocks).
    int i = floor_div((row + 1) * product_blocks.x - 1, cell_rows);
    int j = floor_div((col + 1) * product_blocks.y - 1, size.x);
    return i * product_blocks.y + j;
}

// The light samples' density at e: the block's weight over the total, times env's density
// (e.pdf) within the block; 0 outside the light blocks (product_light_slots: -1).
float fs_mis_light_density(EnvPoint e) {
    if (fs_mis_lights == 0 || !(fs_mis_light_total > 0.0)) return 0.0;
    int block = fs_mis_block_of(e.uv);
    int slot = int(env_product(product_light_slots + block));
    if (slot < 0) return 0.0;
    return fs_mis_light_weight[slot] / fs_mis_light_total * e.pdf / env_product(block);
}

// The light samples of a glossy pixel: systematic sampling of the light blocks by their
// weights (a random start U, sample m where the running weight first passes (m + U)·T/n),
// the point in the block by env's density there (product_block_point, the row from the
// threshold's remainder, the column from a fresh number). Stream STREAM_FS_PRODUCT_LIGHTS.
vec3 fs_mis_light_samples(Surface s, uvec2 pixel, float total) {
    if (!(fs_mis_light_total > 0.0)) return vec3(0.0);
    uint rng = pass_rng(pixel, STREAM_FS_PRODUCT_LIGHTS);
    float start = rand01(rng);
    int count = fs_mis_light_blocks(), base = product_lights;
    // Choose first, then sample (as the grid does: every pixel runs the sampling loop in step).
    int chosen[FS_MIS_ENV];
    float remainder[FS_MIS_ENV];
    int m = 0, last = 0;
    precise float running = 0.0;
    for (int slot = 0; slot < count; ++slot) {
        precise float before = running * float(fs_mis_lights);
        running = running + fs_mis_light_weight[slot];
        if (fs_mis_light_weight[slot] > 0.0) last = slot;
        precise float reached = running * float(fs_mis_lights);  // sample m where the running weight·n first exceeds (m + U)·T
        for (int next = systematic_next(m, fs_mis_lights, start, fs_mis_light_total, reached); m < next; ++m) {
            chosen[m] = slot;
            remainder[m] = env_remainder(systematic_threshold(m, start, fs_mis_light_total), before, reached);
        }
    }
    for (; m < fs_mis_lights; ++m) {  // a threshold rounded past the end: the last light
        chosen[m] = last;
        remainder[m] = BELOW_ONE;
    }
    vec3 sum = vec3(0.0);
    for (int i = 0; i < fs_mis_lights; ++i) {
        sum += fs_mis_glossy_term(s, product_block_point(int(env_product(base + chosen[i])), remainder[i], rand01(rng)),
                                  total);
    }
    return sum;
}
