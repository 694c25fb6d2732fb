// The GGX (Trowbridge-Reitz) microfacet distribution, isotropic, with separable Smith
// shadowing and visible-normal sampling (Heitz 2018); numpy twin: fsgl/materials/ggx.py.
// Vectors are in the shading frame (normal +z) unless said otherwise.

float ggx_ndf(float cos_h, float alpha) {
    if (cos_h <= 0.0) return 0.0;
    float a2 = alpha * alpha;
    float d = cos_h * cos_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// G1(w) = 2 cos / (cos + sqrt(alpha^2 + (1 - alpha^2) cos^2)), 0 below the horizon.
float ggx_g1(float cos_w, float alpha) {
    if (cos_w <= 0.0) return 0.0;
    float a2 = alpha * alpha;
    return 2.0 * cos_w / (cos_w + sqrt(a2 + (1.0 - a2) * cos_w * cos_w));
}

// The view direction in the stretched (alpha = 1) configuration and a frame across it:
// what visible-normal sampling and its inverse need of wo (local, wo.z > 0), once a pixel.
struct VisibleFrame {
    vec3 vh, t1, t2;
};

VisibleFrame ggx_visible_frame(vec3 wo, float alpha) {
    VisibleFrame f;
    f.vh = normalize(vec3(alpha * wo.x, alpha * wo.y, wo.z));
    float length2 = f.vh.x * f.vh.x + f.vh.y * f.vh.y;
    f.t1 = length2 > 0.0 ? vec3(-f.vh.y, f.vh.x, 0.0) * inversesqrt(length2) : vec3(1.0, 0.0, 0.0);
    f.t2 = cross(f.vh, f.t1);
    return f;
}

// A microfacet normal with the density of those visible from wo (through its frame), at the
// point (p1, p2) of the unit disc: a primary sample u's (sqrt(u.x) cos 2 pi u.y, sqrt(u.x)
// sin 2 pi u.y), the polar warp done by the caller (materials/bsdf.glsl).
vec3 ggx_visible_normal_at(VisibleFrame f, float p1, float p2, float alpha) {
    float s = 0.5 * (1.0 + f.vh.z);
    p2 = (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2;
    vec3 nh = p1 * f.t1 + p2 * f.t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * f.vh;
    return normalize(vec3(alpha * nh.x, alpha * nh.y, max(0.0, nh.z)));
}

// ggx_visible_normal_at's sampling inverted: the primary sample that gives microfacet normal h
// (local, visible from the frame's wo); numpy twin: fsgl.materials.ggx.visible_normal_primary.
vec2 ggx_visible_normal_primary(VisibleFrame f, vec3 h, float alpha) {
    vec3 nh = normalize(vec3(h.x / alpha, h.y / alpha, h.z));  // the stretch undone
    float p1 = dot(nh, f.t1);
    float s = 0.5 * (1.0 + f.vh.z);
    float p2 = (dot(nh, f.t2) - (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1))) / s;
    float u2 = atan(p2, p1) / TWO_PI;
    return vec2(clamp(p1 * p1 + p2 * p2, 0.0, 1.0), u2 < 0.0 ? u2 + 1.0 : u2);
}
