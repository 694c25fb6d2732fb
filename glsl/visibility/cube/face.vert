#version 430
// Distance cube face pass (fsgl/visibility/cube.py): one object into one face's tile.
uniform vec3 cube_centre;       // reference point c, world space
uniform mat3 cube_rotation;     // world -> cube frame
uniform mat4 face_projection;   // cube frame -> this face's clip space, guard band included

in vec3 in_position;
in vec2 in_uv;                  // with CUBE_ALPHA: texture coordinates and vertex alpha,
in float in_alpha;              // for the cut-out test of face.frag
out vec3 v_local;               // position relative to c in the cube frame
out vec2 v_uv;
out float v_alpha;

void main() {
    v_uv = in_uv;
    v_alpha = in_alpha;
    v_local = cube_rotation * (in_position - cube_centre);
    gl_Position = face_projection * vec4(v_local, 1.0);
}
