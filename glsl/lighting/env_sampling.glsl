// Environment importance sampling over the whole map (luminance x sin(theta), piecewise
// constant over texel cells), as pbrt-v4 and Mitsuba 3 do; tables from
// fsgl/envmap.py SamplingTables. Needs common/envmap.glsl.
layout(std430, binding = BINDING_ENV_MARGINAL) readonly buffer EnvMarginal { float env_marginal_cdf[]; };
layout(std430, binding = BINDING_ENV_CONDITIONAL) readonly buffer EnvConditional { float env_conditional_cdf[]; };
layout(std430, binding = BINDING_ENV_CELL_PDF) readonly buffer EnvCellPdf { float env_cell_pdf[]; };

// Largest i in [0, n) with cdf[offset + i] <= xi, for a cdf of n+1 entries from 0 to 1.
#define ENV_SEARCH(CDF, OFFSET, N, XI, RESULT) {                        \
    int lo_ = 0, hi_ = (N);                                             \
    while (hi_ - lo_ > 1) {                                             \
        int mid_ = (lo_ + hi_) >> 1;                                    \
        if (CDF[(OFFSET) + mid_] <= (XI)) lo_ = mid_; else hi_ = mid_;  \
    }                                                                   \
    RESULT = lo_; }

float env_pdf_uv_to_solid_angle(float pdf_uv, float v) {
    float sin_theta = sin(PI * v);
    return sin_theta > 0.0 ? pdf_uv / (2.0 * PI * PI * sin_theta) : 0.0;
}

// Returns a world direction; pdf is its solid-angle density.
vec3 env_sample(vec2 xi, out float pdf) {
    ivec2 size = textureSize(env_texels, 0);
    int row, col;
    ENV_SEARCH(env_marginal_cdf, 0, size.y, xi.y, row)
    int offset = row * (size.x + 1);
    ENV_SEARCH(env_conditional_cdf, offset, size.x, xi.x, col)
    float r0 = env_marginal_cdf[row], r1 = env_marginal_cdf[row + 1];
    float c0 = env_conditional_cdf[offset + col], c1 = env_conditional_cdf[offset + col + 1];
    float dv = r1 > r0 ? clamp((xi.y - r0) / (r1 - r0), 0.0, 0.99999994) : 0.5;
    float du = c1 > c0 ? clamp((xi.x - c0) / (c1 - c0), 0.0, 0.99999994) : 0.5;
    vec2 uv = vec2((float(col) + du) / float(size.x), (float(row) + dv) / float(size.y));
    pdf = env_pdf_uv_to_solid_angle(env_cell_pdf[row * size.x + col], uv.y);
    return transpose(env_world_to_local) * env_uv_to_direction(uv);
}

float env_pdf(vec3 dir_world) {
    ivec2 size = textureSize(env_texels, 0);
    vec2 uv = env_direction_to_uv(normalize(env_world_to_local * dir_world));
    int col = min(int(uv.x * float(size.x)), size.x - 1);
    int row = min(int(uv.y * float(size.y)), size.y - 1);
    return env_pdf_uv_to_solid_angle(env_cell_pdf[row * size.x + col], uv.y);
}
