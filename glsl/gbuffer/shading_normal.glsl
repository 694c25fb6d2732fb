// Two-sided surfaces (docs/conventions.md 5): the side is chosen once, from the geometric
// normal, and the shading normal is brought into its hemisphere (numpy twin:
// fsgl/shading_normal.py). Flipping the two toward the eye independently left ns·ng < 0 at
// silhouettes, where visibility() then blocked nearly every direction drawn about ns.

// The least cosine between the shading and the geometric normal: below it ns is bent
// toward ng, so that the hemisphere about ns is never mostly below the surface: the
// define SHADING_NORMAL_MIN_COS of every program (fsgl/shared_constants.py).

// The geometric normal on the eye's side.
vec3 facing_geometric(vec3 ng, vec3 to_eye) {
    return dot(ng, to_eye) < 0.0 ? -ng : ng;
}

// The unit shading normal for the interpolated vertex normal n and the eye-facing geometric
// normal ng (unit, or 0 for a degenerate triangle): n turned into ng's hemisphere (pbrt-v4's
// FaceForward), bent by the least amount to a cosine of at least SHADING_NORMAL_MIN_COS, and
// ng itself where n is near zero or not finite.
vec3 shading_normal(vec3 n, vec3 ng, vec3 to_eye) {
    float len2 = dot(n, n);
    bool usable = len2 > 1e-12 && len2 < 1e30;  // false for NaN and Inf
    if (dot(ng, ng) == 0.0) {  // degenerate triangle: n alone decides, toward the eye
        if (!usable) return normalize(to_eye);
        n *= inversesqrt(len2);
        return dot(n, to_eye) < 0.0 ? -n : n;
    }
    if (!usable) return ng;
    n *= inversesqrt(len2);
    float c = dot(n, ng);
    if (c < 0.0) {
        n = -n;
        c = -c;
    }
    if (c < SHADING_NORMAL_MIN_COS) n = normalize(n + (SHADING_NORMAL_MIN_COS - c) * ng);
    return n;
}
