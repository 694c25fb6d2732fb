#version 430
// Lighting pass: one sampler's estimate per pixel (SAMPLER_GLSL names its file) plus the
// punctual lights' exact share (punctual.glsl) and the emissive surfaces' (emitters.glsl); pixels
// without geometry show the environment along the camera ray, or nothing (alpha 0).
#include "../common/constants.glsl"
#include "../common/random.glsl"
#include "../common/envmap.glsl"
#include "../common/hemisphere.glsl"
#include "../common/camera.glsl"
#include "../visibility/visibility.glsl"
#include "env_sampling.glsl"
// ggx.glsl before surface.glsl: a Surface keeps its VisibleFrame.
#include "../materials/ggx.glsl"
#include "surface.glsl"
#include "../materials/bsdf.glsl"
#include "punctual.glsl"

uniform vec3 camera_right, camera_up;
uniform vec2 camera_tan;   // (tan(fov_y/2) * aspect, tan(fov_y/2)); orthographic (0, 0)
uniform ivec2 image_size;
uniform vec2 pixel_jitter; // sample offset from the pixel centre, GL window pixels (y up)
uniform uint seed;
uniform uint pass_index;   // progressive passes (reference) and accumulated frames

#include "pixel_sampling.glsl"
#include "../sampling/pass_spp.glsl"
#include "../common/atlas.glsl"
#include "emitters.glsl"
// The sampler (fsgl/sampling/registry.py): a pixel sampler's file defines estimate(); a
// grid sampler's defines select_cells(), and grid_estimator.glsl the estimate() around it.
#include SAMPLER_GLSL
#if GRID_SAMPLER
#include "../sampling/grid_estimator.glsl"
#endif

out vec4 color;

// The edge passes of anti-aliasing (fsgl/edges.py) shade only the pixels marked here.
uniform bool edge_masked;
uniform sampler2D edge_mask;
// A transparent background (fsgl.settings.BACKGROUNDS): no sky; alpha 0 where no object is.
uniform bool transparent_background;

void main() {
    ivec2 texel = ivec2(gl_FragCoord.xy);
    if (edge_masked && texelFetch(edge_mask, texel, 0).r == 0.0) discard;
    // Image coordinates: i to the right, j down from the top row (docs/conventions.md 4).
    uvec2 pixel = uvec2(texel.x, image_size.y - 1 - texel.y);
    Surface s;
    if (!read_surface(texel, s)) {
        if (transparent_background) {
            color = vec4(0.0);
            return;
        }
        vec2 ndc = (vec2(texel) + 0.5 + pixel_jitter) / vec2(image_size) * 2.0 - 1.0;
        vec3 d = camera_forward + ndc.x * camera_tan.x * camera_right + ndc.y * camera_tan.y * camera_up;
        color = vec4(env_radiance(normalize(d)), 1.0);
        return;
    }
    // Not from the seed: a deterministic sampler (fs) stays so; passes and frames differ.
    shadow_rays_begin(seed_for(pixel, pass_index * GOLDEN_RATIO_32, STREAM_SHADOW_RAYS));
    color = vec4(s.emission + estimate(s, pixel) + punctual_lights(s) + emitted_light(s, pixel), 1.0);
}
