// The camera, as the G-buffer and the lighting pass see it (fsgl.scene.Camera; the
// uniforms: fsgl/passes/camera_uniforms.py, docs/conventions.md 4).
uniform vec3 eye;             // perspective: where every camera ray starts
uniform vec3 camera_forward;  // unit view direction
uniform bool orthographic;    // camera rays parallel to camera_forward, from the image plane

// From surface point p back along its camera ray, toward the camera (not unit length).
vec3 to_camera(vec3 p) {
    return orthographic ? -camera_forward : eye - p;
}
