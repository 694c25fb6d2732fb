#version 430
// A textured rectangle in framebuffer pixels (origin top-left): four vertices, a strip.

uniform vec4 rect;      // x, y of the top-left corner, width, height (pixels)
uniform vec2 viewport;  // framebuffer size, pixels

out vec2 uv;

void main() {
    vec2 corner = vec2(gl_VertexID & 1, (gl_VertexID >> 1) & 1);
    uv = corner;  // texture row 0 (the text image's top) at the rectangle's top
    vec2 px = rect.xy + corner * rect.zw;
    gl_Position = vec4(px.x / viewport.x * 2.0 - 1.0, 1.0 - px.y / viewport.y * 2.0, 0.0, 1.0);
}
