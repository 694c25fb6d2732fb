// Orthonormal frame around a unit normal (Duff et al. 2017, branchless) and the
// primary-sample-space warp of docs/conventions.md section 6; twin of fsgl/hemisphere.py.
void orthonormal_frame(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

// u in [0,1)^2 -> local direction (r cos phi, r sin phi, sqrt(1 - u1)), r = sqrt(u1).
// With this map J * cos / pi = 1: the cosine-weighted hemisphere.
vec3 cosine_warp(vec2 u) {
    float r = sqrt(u.x), phi = TWO_PI * u.y;
    return vec3(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u.x)));
}

vec3 to_world(vec3 local, vec3 t, vec3 b, vec3 n) {
    return local.x * t + local.y * b + local.z * n;
}
