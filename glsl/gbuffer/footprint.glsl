// The pixel's footprint in texture space, from the triangle (pbrt-v4's ray differentials):
// where the camera rays through the neighbouring pixels meet this triangle's plane, mapped
// to texture coordinates by the triangle's own uv Jacobian. Every texture lookup of the
// G-buffer pass is filtered over it (material.glsl's anisotropic_texture), so none depends
// on derivatives taken after a discard or inside a non-uniform branch, where GLSL leaves
// them undefined. Computed once, first thing in main (gbuffer.frag).
#include "../common/camera.glsl"
// A camera ray's change per pixel to the right / up (fsgl/passes/camera_uniforms.py:
// pixel_steps): perspective, of its direction at unit forward component; orthographic, of
// its origin, in world units.
uniform vec3 pixel_step_x;
uniform vec3 pixel_step_y;
// The share of the pixel one lookup filters: 1, or 1/sqrt(K) (at least 1/8) where K
// positions of the pixel are averaged (pbrt-v4 scales its ray differentials so): a box
// reference's lookups then filter their own part of the pixel, not the whole pixel each.
uniform float footprint_scale;

// The most a neighbouring ray may stretch the footprint, as a multiple of the pixel's own
// distance: at grazing angles the neighbour ray runs (nearly) parallel to the plane.
#define FOOTPRINT_MAX_STRETCH 1e3

// A texture lookup: the point and its footprint's two axes, all in texture coordinates.
struct TexturePoint {
    vec2 uv;
    vec2 dx;
    vec2 dy;
};

// The fragment's lookup in each texture coordinate set (a texture reads one: material.glsl).
struct TexturePoints {
    TexturePoint set0;
    TexturePoint set1;
};

// The step on the plane (point p, normal n) from p to where the ray eye + t (d + step)
// meets it; d = (p - eye) / its forward component, so that d + step is the neighbour's ray.
vec3 plane_step(vec3 p, vec3 n, vec3 d, vec3 step) {
    float towards = dot(n, d);
    float neighbour = dot(n, d + step);
    // Where the neighbour ray misses the plane (or meets it far out), it is held at the
    // greatest stretch on the same side: a very wide footprint, never an infinite one.
    float least = abs(towards) / FOOTPRINT_MAX_STRETCH;
    neighbour = towards < 0.0 ? min(neighbour, -least) : max(neighbour, least);
    return (d + step) * (towards / neighbour) - d;
}

// The same for parallel rays (orthographic): from p to where the ray moved by `step` (world
// units, across the view) meets the plane through p of normal n.
vec3 parallel_step(vec3 n, vec3 step) {
    float towards = dot(n, camera_forward);
    float least = 1.0 / FOOTPRINT_MAX_STRETCH;  // the greatest stretch, as above
    towards = towards < 0.0 ? min(towards, -least) : max(towards, least);
    return step - camera_forward * (dot(n, step) / towards);
}

// The footprint at the fragment's uv and world position p on a triangle of unit geometric
// normal n. The triangle's Jacobian J = d uv / d p comes from quad derivatives, exact for
// two functions that are both affine on the triangle (uv = J p + c there); where the quad
// sees the triangle edge-on (no inverse), the quad derivatives themselves are the footprint.
TexturePoint footprint(vec2 uv, vec3 p, vec3 n) {
    mat2 screen_uv = mat2(dFdx(uv), dFdy(uv));
    mat3x2 screen_p = transpose(mat2x3(dFdx(p), dFdy(p)));
    TexturePoint quad = TexturePoint(uv, footprint_scale * screen_uv[0], footprint_scale * screen_uv[1]);
    mat2 gram = screen_p * transpose(screen_p);
    if (!(determinant(gram) > 1e-6 * gram[0][0] * gram[1][1]) || dot(n, n) == 0.0) return quad;
    mat3x2 jacobian = screen_uv * inverse(gram) * screen_p;  // 2 rows, 3 columns
    vec3 step_x, step_y;
    if (orthographic) {
        step_x = parallel_step(n, pixel_step_x);
        step_y = parallel_step(n, pixel_step_y);
    } else {
        float forward = dot(p - eye, camera_forward);
        vec3 d = (p - eye) / forward;
        step_x = forward * plane_step(p, n, d, pixel_step_x);
        step_y = forward * plane_step(p, n, d, pixel_step_y);
    }
    vec4 axes = footprint_scale * vec4(jacobian * step_x, jacobian * step_y);
    bool finite = all(lessThan(abs(axes), vec4(1e30)));  // false for NaN too
    return finite ? TexturePoint(uv, axes.xy, axes.zw) : quad;
}
