#version 430
// Distance cube face pass (fsgl/visibility/cube.py): one object into one face's tile.
uniform vec3 cube_centre;       // reference point c, world space
uniform mat3 cube_rotation;     // world -> cube frame
uniform mat4 face_projection;   // cube frame -> this face's clip space, guard band included

in vec3 in_position;
out vec3 v_local;               // position relative to c in the cube frame

void main() {
    v_local = cube_rotation * (in_position - cube_centre);
    gl_Position = face_projection * vec4(v_local, 1.0);
}
