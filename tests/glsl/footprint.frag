#version 430
// Writes glsl/gbuffer/footprint.glsl's texture footprint of each pixel of one triangle
// (drawn by gbuffer/gbuffer.vert): xy its axis along x, zw along y (tests/test_footprint.py).
#include "gbuffer/footprint.glsl"

uniform vec3 triangle_normal;

in vec3 v_position;
in vec2 v_uv;
in vec3 v_normal;
in vec4 v_tangent;
in vec4 v_color;
in float v_view_depth;

out vec4 axes;

void main() {
    TexturePoint at = footprint(v_uv, v_position, triangle_normal);
    axes = vec4(at.dx, at.dy);
}
