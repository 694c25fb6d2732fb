#version 430
// The lighting pass's triangles, corners in clip space from a vertex buffer
// (fsgl/passes/pixel_mask.py): one over the whole viewport, or the edge passes' tiles.
in vec2 corner;

void main() {
    gl_Position = vec4(corner, 0.0, 1.0);
}
