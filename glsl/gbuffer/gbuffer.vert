#version 430
// G-buffer pass: world-space vertices in, one draw for the whole scene.
uniform mat4 view_projection;
uniform mat4 view;

in vec3 in_position;
in vec3 in_normal;
in vec3 in_albedo;

out vec3 v_position;
out vec3 v_normal;
out vec3 v_albedo;
out float v_view_depth;

void main() {
    v_position = in_position;
    v_normal = in_normal;
    v_albedo = in_albedo;
    v_view_depth = -(view * vec4(in_position, 1.0)).z;
    gl_Position = view_projection * vec4(in_position, 1.0);
}
