#version 430
// G-buffer pass: world-space vertices in, one draw per object (its material's uniforms).
uniform mat4 view_projection;
uniform mat4 view;

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;        // texture coordinate set 0 (0 where the mesh has none)
in vec2 in_uv1;       // texture coordinate set 1 (0 where the mesh has none)
in vec4 in_tangent;   // xyz tangent, w handedness (0 where the mesh has none)
in vec4 in_color;     // linear vertex colour, multiplies the material's (1 where the mesh has none)

out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
out vec2 v_uv1;
out vec4 v_tangent;
out vec4 v_color;
out float v_view_depth;

void main() {
    v_position = in_position;
    v_normal = in_normal;
    v_uv = in_uv;
    v_uv1 = in_uv1;
    v_tangent = in_tangent;
    v_color = in_color;
    v_view_depth = -(view * vec4(in_position, 1.0)).z;
    gl_Position = view_projection * vec4(in_position, 1.0);
}
