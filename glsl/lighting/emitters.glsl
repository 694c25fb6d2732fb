// Emissive surfaces as lights (fsgl/emitters.py: the estimator and the tables' layout):
// emitter_samples points on the emissive triangles per pixel and pass, each adding
// Le · f·cos · |cos_y| / (d² p_area) · v / N. EMITTERS 0 (nothing emits) compiles none of it.
// Needs surface.glsl, materials/bsdf.glsl, visibility/visibility.glsl, common/random.glsl,
// common/atlas.glsl and pixel_sampling.glsl (pass_rng).
#if EMITTERS
#define EMITTER_TRIANGLE_RECORD 8
#define EMITTER_MATERIAL_RECORD 10
layout(std430, binding = BINDING_EMITTER_TRIANGLES) readonly buffer EmitterTriangles { vec4 emitter_triangles[]; };
layout(std430, binding = BINDING_EMITTER_MATERIALS) readonly buffer EmitterMaterials { vec4 emitter_materials[]; };
layout(binding = UNIT_EMITTER_ATLAS) uniform sampler2D emitter_atlas;
uniform int emitter_count;    // emissive triangles
uniform int emitter_samples;  // per pixel and pass (fsgl.emitters.emitter_samples)

// The triangle whose cumulative probability first reaches u (binary search of the cdf).
int emitter_pick(float u) {
    int lo = 0, hi = emitter_count - 1;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (emitter_triangles[EMITTER_TRIANGLE_RECORD * mid].w < u) lo = mid + 1; else hi = mid;
    }
    return lo;
}

// The probability that emitter_pick returns j, exactly: u is a multiple of 2^-24
// (rand01), and j is picked for cdf[j-1] < u <= cdf[j] (j = 0 from u = 0 on). The
// difference of the two cdf values instead would be off by up to a grid step, a large
// share of a small triangle's probability where there are many.
float emitter_probability(int j, float cdf) {
    float steps = 1.0 / INV_2_24;  // 2^24, exact: rand01's grid
    float above = min(floor(cdf * steps), steps - 1.0);
    float below = j > 0 ? floor(emitter_triangles[EMITTER_TRIANGLE_RECORD * (j - 1)].w * steps) : -1.0;
    return (above - below) * INV_2_24;
}

vec3 emitted_light(Surface s, uvec2 pixel) {
    uint rng = pass_rng(pixel, STREAM_EMITTERS);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < emitter_samples; ++k) {
        float u0 = rand01(rng), u1 = rand01(rng), u2 = rand01(rng);
        int j = emitter_pick(u0);
        int base = EMITTER_TRIANGLE_RECORD * j;
        vec4 r0 = emitter_triangles[base], r1 = emitter_triangles[base + 1], r2 = emitter_triangles[base + 2];
        float probability = emitter_probability(j, r0.w);
        // A uniform point on the triangle: weights (1 - r, u2 r) of v1 and v2, r = sqrt(u1).
        float r = sqrt(u1);
        vec2 b = vec2(r * (1.0 - u2), r * u2);
        vec3 y = r0.xyz + b.x * r1.xyz + b.y * r2.xyz;
        vec3 n_y = cross(r1.xyz, r2.xyz);  // the front, counter-clockwise
        vec3 to_y = y - s.position;
        float d2 = dot(to_y, to_y);
        float area = r1.w;
        if (!(d2 > 0.0) || !(area > 0.0) || !(probability > 0.0)) continue;
        float d = sqrt(d2);
        vec3 wi = to_y / d;
        float cos_y = -dot(normalize(n_y), wi);  // > 0: the ray meets its front
        vec4 r4 = emitter_triangles[base + 4];
        if (r4.z != 0.0 && cos_y <= 0.0) continue;  // a single-sided emitter, seen from behind
        if (dot(s.geometric, wi) <= 0.0) continue;
        vec3 f_cos = bsdf_eval(s, wi);
        if (all(equal(f_cos, vec3(0.0)))) continue;
        int m = EMITTER_MATERIAL_RECORD * int(r2.w);
        vec4 factor = emitter_materials[m];
        vec4 r3 = emitter_triangles[base + 3];
        vec2 uv = (1.0 - b.x - b.y) * r3.xy + b.x * r3.zw + b.y * r4.xy;
        vec3 le = factor.rgb;
        if (factor.w != 0.0) {
            le *= atlas_lookup(emitter_atlas, emitter_materials[m + 1], emitter_materials[m + 2],
                               emitter_materials[m + 3], emitter_materials[m + 4], uv).rgb;
        }
        vec4 coverage = emitter_materials[m + 5];  // alpha mode, cutoff, base alpha, has a texture
        if (coverage.x != float(ALPHA_OPAQUE)) {  // a cut-out emitter emits where it covers
            vec3 corner_alpha = emitter_triangles[base + 5].xyz;  // vertex colours' alpha
            vec4 r6 = emitter_triangles[base + 6], r7 = emitter_triangles[base + 7];
            vec2 coverage_uv = (1.0 - b.x - b.y) * r6.xy + b.x * r6.zw + b.y * r7.xy;  // its own set's
            float a = coverage.z * dot(vec3(1.0 - b.x - b.y, b.x, b.y), corner_alpha) * (coverage.w != 0.0
                ? atlas_lookup(emitter_atlas, emitter_materials[m + 6], emitter_materials[m + 7],
                               emitter_materials[m + 8], emitter_materials[m + 9], coverage_uv).a : 1.0);
            le *= coverage.x == float(ALPHA_MASK) ? step(coverage.y, a) : a;
        }
        if (all(equal(le, vec3(0.0))) || occluded_to_point(s.position, s.geometric, s.shadow_offset, y)) continue;
        // p_area = probability / area; the solid angle's Jacobian |cos_y| / d².
        sum += le * f_cos * (abs(cos_y) * area / (d2 * probability));
    }
    return sum / float(emitter_samples);
}
#else
vec3 emitted_light(Surface s, uvec2 pixel) {
    return vec3(0.0);
}
#endif
