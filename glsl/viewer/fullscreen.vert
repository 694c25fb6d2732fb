#version 430
// One triangle covering the viewport; no vertex buffer needed. `screen` is the position in
// the viewport, (0, 0) at its bottom-left corner and (1, 1) at its top-right.

out vec2 screen;

void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    screen = p;
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
