#version 430
// The edge mask of anti-aliasing on the GPU (fsgl/passes/edge_pass.py; numpy twin:
// fsgl/edges.py edge_mask, which says why each test is there). One draw per sub-pixel
// position k >= 1 compares its G-buffer sample ("b") with the centre's ("a"); the first
// draw also compares the centre sample with its four neighbours' of the same object. A
// pixel that differs writes 1, the others are discarded: the draws OR into the mask.
// The thresholds are fsgl/edges.py's, as #defines (EDGE_*).

// Sample a's targets, then sample b's (the units are fsgl.passes.edge_pass's).
uniform sampler2D a_position, a_normal, a_geometric, a_albedo, a_material, a_emission, a_specular;
uniform sampler2D b_position, b_normal, b_geometric, b_albedo, b_material, b_emission, b_specular;
uniform ivec2 image_size;
uniform bool shading;     // the shading-detail tests too, not geometry alone
uniform bool neighbours;  // this draw also compares a's pixel with its neighbours

layout(location = 0) out float out_edge;

struct Sample {
    bool covered;
    float depth, object;
    vec3 normal, albedo, emission, specular, material;  // material: metallic, GGX alpha, kind
};

#define READ_SAMPLE(P, texel) Sample(texelFetch(P##_position, texel, 0).w > 0.0, \
    texelFetch(P##_normal, texel, 0).w, texelFetch(P##_geometric, texel, 0).w, \
    texelFetch(P##_normal, texel, 0).xyz, texelFetch(P##_albedo, texel, 0).rgb, \
    texelFetch(P##_emission, texel, 0).rgb, texelFetch(P##_specular, texel, 0).rgb, \
    texelFetch(P##_material, texel, 0).xyz)

// numpy's einsum order, no fused multiply-add: the twin's rounding.
float normal_cos(Sample a, Sample b) {
    precise float c = a.normal.x * b.normal.x + a.normal.y * b.normal.y;
    precise float d = c + a.normal.z * b.normal.z;
    return d;
}

bool contrast(vec3 a, vec3 b) {
    vec3 brighter = max(max(a, b), vec3(EDGE_COLOR_FLOOR));
    return any(greaterThan(abs(a - b), EDGE_COLOR_CONTRAST * brighter));
}

bool geometry_differs(Sample a, Sample b) {
    if (a.covered != b.covered) return true;
    if (!a.covered) return false;
    bool turned = normal_cos(a, b) < EDGE_COS_NORMAL;
    bool jumped = abs(b.depth - a.depth) > EDGE_DEPTH_RATIO * min(a.depth, b.depth);
    return a.object != b.object || turned || jumped;
}

bool shading_differs(Sample a, Sample b) {
    if (!(a.covered && b.covered)) return false;
    float alpha_lo = min(a.material.y, b.material.y), alpha_hi = max(a.material.y, b.material.y);
    bool glossy = alpha_lo < EDGE_GLOSSY_ALPHA;
    return contrast(a.albedo, b.albedo) || contrast(a.emission, b.emission) || contrast(a.specular, b.specular)
        || abs(a.material.x - b.material.x) > EDGE_METALLIC
        || alpha_hi > EDGE_ALPHA_RATIO * alpha_lo
        || a.material.z != b.material.z
        || (glossy && normal_cos(a, b) < EDGE_COS_GLOSSY_NORMAL);
}

// Whether the centre sample at `texel` and its neighbour at `texel + step` (inside the
// image) see one object with different shading.
bool neighbour_differs(Sample a, ivec2 texel, ivec2 step) {
    ivec2 there = texel + step;
    if (any(lessThan(there, ivec2(0))) || any(greaterThanEqual(there, image_size))) return false;
    Sample n = READ_SAMPLE(a, there);
    return a.object == n.object && shading_differs(a, n);
}

void main() {
    ivec2 texel = ivec2(gl_FragCoord.xy);
    Sample a = READ_SAMPLE(a, texel);
    Sample b = READ_SAMPLE(b, texel);
    bool edge = geometry_differs(a, b) || (shading && shading_differs(a, b));
    if (neighbours && shading && !edge) {
        edge = neighbour_differs(a, texel, ivec2(1, 0)) || neighbour_differs(a, texel, ivec2(-1, 0))
            || neighbour_differs(a, texel, ivec2(0, 1)) || neighbour_differs(a, texel, ivec2(0, -1));
    }
    if (!edge) discard;
    out_edge = 1.0;
}
