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

// A microfacet normal with the density of those visible from wo (local, wo.z > 0).
// The view direction in the stretched (alpha = 1) configuration and a frame across it.
void ggx_visible_frame(vec3 wo, float alpha, out vec3 vh, out vec3 t1, out vec3 t2) {
    vh = normalize(vec3(alpha * wo.x, alpha * wo.y, wo.z));
    float length2 = vh.x * vh.x + vh.y * vh.y;
    t1 = length2 > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(length2) : vec3(1.0, 0.0, 0.0);
    t2 = cross(vh, t1);
}

vec3 ggx_sample_visible_normal(vec3 wo, vec2 u, float alpha) {
    vec3 vh, t1, t2;
    ggx_visible_frame(wo, alpha, vh, t1, t2);
    float r = sqrt(u.x), phi = TWO_PI * u.y;
    float p1 = r * cos(phi), p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    return normalize(vec3(alpha * nh.x, alpha * nh.y, max(0.0, nh.z)));
}

// The solid-angle density of a reflection drawn through the visible normals.
float ggx_reflection_pdf(float cos_o, float cos_h, float alpha) {
    return ggx_g1(cos_o, alpha) * ggx_ndf(cos_h, alpha) / (4.0 * cos_o);
}

// ggx_sample_visible_normal inverted: the primary sample that gives microfacet normal h
// (local, visible from wo); numpy twin: fsgl.materials.ggx.visible_normal_primary.
vec2 ggx_visible_normal_primary(vec3 wo, vec3 h, float alpha) {
    vec3 vh, t1, t2;
    ggx_visible_frame(wo, alpha, vh, t1, t2);
    vec3 nh = normalize(vec3(h.x / alpha, h.y / alpha, h.z));  // the stretch undone
    float p1 = dot(nh, t1);
    float s = 0.5 * (1.0 + vh.z);
    float p2 = (dot(nh, t2) - (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1))) / s;
    float u2 = atan(p2, p1) / TWO_PI;
    return vec2(clamp(p1 * p1 + p2 * p2, 0.0, 1.0), u2 < 0.0 ? u2 + 1.0 : u2);
}
