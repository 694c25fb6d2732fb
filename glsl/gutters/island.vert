#version 430
// One texture-space triangle (per instance) drawn as its bounding box grown by a texel on
// every side (fsgl/passes/uv_islands.py): every texel a lookup inside it can read has its
// centre in there. v maps to y unflipped, so that the target's row 0 is the image's top.
uniform vec2 texture_size;  // texels

in vec2 in_a;  // the triangle's corners, in texture coordinates
in vec2 in_b;
in vec2 in_c;

flat out vec2 a;  // the same in texels
flat out vec2 b;
flat out vec2 c;

void main() {
    a = in_a * texture_size;
    b = in_b * texture_size;
    c = in_c * texture_size;
    vec2 lo = min(a, min(b, c)) - 1.0;
    vec2 hi = max(a, max(b, c)) + 1.0;
    vec2 corner = vec2(gl_VertexID & 1, gl_VertexID >> 1);  // a triangle strip of 4
    gl_Position = vec4(mix(lo, hi, corner) / texture_size * 2.0 - 1.0, 0.0, 1.0);
}
