#version 430
// Stores |x - c| of the fragment; the depth test keeps the nearest. With `peel`, only
// fragments beyond the previous layer's distance at this texel count (depth peeling),
// so the passes give the first, second, ... surface along each direction from c.
uniform float depth_scale;          // 1 / (a distance beyond the object, seen from c)
uniform bool peel;
uniform sampler2D previous_layer;   // same atlas layout, nearest filtering

in vec3 v_local;
in vec2 v_uv;
in float v_alpha;
layout(location = 0) out float out_distance;

// With CUBE_ALPHA (a scene with cut-out surfaces): the object's cut-out material record
// (fsgl/visibility/bvh_alpha.py), -1 for an opaque one; its fragments count where it covers.
#if CUBE_ALPHA
#include "../../common/atlas.glsl"
#include "../cut_out.glsl"
uniform int cut_out_material;
#endif

void main() {
#if CUBE_ALPHA
    if (cut_out_material >= 0 && !cut_out_covers(cut_out_of(cut_out_material, v_alpha, v_uv))) discard;
#endif
    float d = length(v_local);
    // The same triangle rasterises to the same texel bit for bit in every pass, so its
    // own fragment is discarded; surfaces nearer than 1e-6 relative merge into one.
    if (peel && d <= texelFetch(previous_layer, ivec2(gl_FragCoord.xy), 0).r * (1.0 + 1e-6)) discard;
    out_distance = d;
    gl_FragDepth = clamp(d * depth_scale, 0.0, 1.0);  // linear: 24 bits over the object's reach
}
