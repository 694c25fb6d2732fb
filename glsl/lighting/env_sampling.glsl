// Environment importance sampling over the whole map with a piecewise-bilinear density
// ∝ luminance x sin(theta), interpolated as the radiance is (Mitsuba 3's envmap does the
// same); numpy twin: SamplingTables in fsgl/envmap.py. The density at the texels is the
// alpha of env_texels (common/envmap.glsl). A cell between four texels is chosen by the
// tables, then the point inside it from the cell's bilinear density. Needs common/envmap.glsl.
// The tables are R32F buffer textures, entry i at texel i (fsgl/passes/lighting.py:
// table_texture; fsgl/gl/buffer_textures.py says why not 2D textures or storage buffers).
#include "../common/cdf_search.glsl"

layout(binding = UNIT_ENV_MARGINAL) uniform samplerBuffer env_marginal_table;
layout(binding = UNIT_ENV_CONDITIONAL) uniform samplerBuffer env_conditional_table;
// The searches' guides (fsgl/cdf_guide.py), CDF_GUIDE_CELLS + 1 entries each: the marginal
// CDF's, then each row's conditional's.
layout(binding = UNIT_ENV_GUIDES) uniform samplerBuffer env_guide_table;

float table_entry(samplerBuffer table, int i) {
    return texelFetch(table, i).r;
}
float env_marginal_cdf(int i) { return table_entry(env_marginal_table, i); }
float env_conditional_cdf(int i) { return table_entry(env_conditional_table, i); }
float env_guide(int i) { return table_entry(env_guide_table, i); }

// Where xi lies in the CDF step lo..hi it fell in, in [0, 1); 0.5 for a step of no width.
float env_remainder(float xi, float lo, float hi) {
    return hi > lo ? clamp((xi - lo) / (hi - lo), 0.0, BELOW_ONE) : 0.5;
}

// A density over the map's (u, v) as one over solid angle, at a direction of sin(theta).
float env_pdf_uv_to_solid_angle(float pdf_uv, float sin_theta) {
    return sin_theta > 0.0 ? pdf_uv / (2.0 * PI * PI * sin_theta) : 0.0;
}

// x in [0, 1) with density ∝ (1 - x) a + x b, by pbrt-v4's SampleLinear.
float env_sample_linear(float xi, float a, float b) {
    float root = sqrt((1.0 - xi) * a * a + xi * b * b);
    float x = a + root > 0.0 ? xi * (a + b) / (a + root) : xi;
    return min(a == b ? xi : x, BELOW_ONE);
}

// A direction and what the map says there: env's solid-angle density and the radiance.
// Samples that the tables choose get both from the texels that chose them; any other
// direction from one lookup (env_at).
struct EnvPoint {
    vec3 w;         // world direction
    vec2 uv;        // its map coordinates
    float pdf;      // env's solid-angle density at w
    vec3 radiance;  // the map's (bilinear) radiance at w
};

// The point of cell (row, col) at uniforms (dv, du) that follows the cell's bilinear
// density. Its radiance is interpolated from the four texels whose density chose it, at
// the point itself: a lookup from the direction would pay atan and acos again, and float32
// trigonometry would move it by up to a fraction of a texel from where the density was.
EnvPoint env_cell_point(int row, int col, float dv, float du) {
    ivec2 size = env_size;
    int right = col + 1 == size.x ? 0 : col + 1;
    vec4 q00 = env_texel(col, row), q01 = env_texel(right, row);
    vec4 q10 = env_texel(col, row + 1), q11 = env_texel(right, row + 1);
    float t = env_sample_linear(dv, q00.a + q01.a, q10.a + q11.a);
    float left_edge = q00.a + t * (q10.a - q00.a), right_edge = q01.a + t * (q11.a - q01.a);
    float s = env_sample_linear(du, left_edge, right_edge);
    vec2 uv = vec2(fract((float(col) + 0.5 + s) / float(size.x)), (float(row) + t) / float(size.y - 1));
    vec3 radiance = mix(mix(q00.rgb, q01.rgb, s), mix(q10.rgb, q11.rgb, s), t);
    float sin_theta;
    vec3 direction = env_uv_to_direction(uv, sin_theta);
    return EnvPoint(transpose(env_world_to_local) * direction, uv,
                    env_pdf_uv_to_solid_angle(left_edge + s * (right_edge - left_edge), sin_theta), radiance);
}

// An env sample at primary sample xi.
EnvPoint env_sample(vec2 xi) {
    ivec2 size = env_size;
    int rows = size.y - 1;
    int row, col;
    int cells = int(CDF_GUIDE_CELLS);
    ENV_GUIDED_SEARCH(env_marginal_cdf, 0, env_guide, 0, cells, xi.y, xi.y, row)
    int offset = row * (size.x + 1);
    ENV_GUIDED_SEARCH(env_conditional_cdf, offset, env_guide, (row + 1) * (cells + 1), cells, xi.x, xi.x, col)
    float r0 = env_marginal_cdf(row), r1 = env_marginal_cdf(row + 1);
    float c0 = env_conditional_cdf(offset + col), c1 = env_conditional_cdf(offset + col + 1);
    return env_cell_point(row, col, env_remainder(xi.y, r0, r1), env_remainder(xi.x, c0, c1));
}

// The density and radiance at world direction w (a BSDF's sample): one (u, v), one lookup.
// sin(theta) from the direction itself, sqrt(1 - y^2), where sin(PI v) would pay a sine.
EnvPoint env_at(vec3 w) {
    vec3 d = normalize(env_world_to_local * w);
    vec2 uv = env_direction_to_uv(d);
    vec4 texel = env_lookup_uv4(uv);
    float sin_theta = sqrt(max(0.0, (1.0 - d.y) * (1.0 + d.y)));
    return EnvPoint(w, uv, env_pdf_uv_to_solid_angle(texel.a, sin_theta), texel.rgb);
}
