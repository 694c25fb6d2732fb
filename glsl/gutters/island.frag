#version 430
// Keeps the texels whose one-texel square about the centre meets the triangle: those a
// bilinear lookup at a point of it reads (their centres are under a texel away on each
// axis). The separating-axis test on x, y and the edge normals; numpy twin:
// fsgl.materials.gutters.square_meets_triangle.
flat in vec2 a;
flat in vec2 b;
flat in vec2 c;

out float island;

// Whether the axis separates the triangle from the square of half-side 1 about `centre`.
bool separates(vec2 axis, vec2 centre) {
    vec3 projected = vec3(dot(a, axis), dot(b, axis), dot(c, axis));
    float reach = abs(axis.x) + abs(axis.y);
    float at = dot(centre, axis);
    return at - reach > max(projected.x, max(projected.y, projected.z))
        || at + reach < min(projected.x, min(projected.y, projected.z));
}

void main() {
    vec2 centre = gl_FragCoord.xy;
    vec2 ab = b - a, bc = c - b, ca = a - c;
    if (separates(vec2(1.0, 0.0), centre) || separates(vec2(0.0, 1.0), centre)
        || separates(vec2(-ab.y, ab.x), centre) || separates(vec2(-bc.y, bc.x), centre)
        || separates(vec2(-ca.y, ca.x), centre)) discard;
    island = 1.0;
}
