#version 430
// Stores |x - c| of the fragment; the depth test keeps the nearest. With `peel`, only
// fragments beyond the previous layer's distance at this texel count (depth peeling),
// so the passes give the first, second, ... surface along each direction from c.
uniform float depth_scale;          // 1 / (a distance beyond the object, seen from c)
uniform bool peel;
uniform sampler2D previous_layer;   // same atlas layout, nearest filtering

in vec3 v_local;
layout(location = 0) out float out_distance;

void main() {
    float d = length(v_local);
    // The same triangle rasterises to the same texel bit for bit in every pass, so its
    // own fragment is discarded; surfaces nearer than 1e-6 relative merge into one.
    if (peel && d <= texelFetch(previous_layer, ivec2(gl_FragCoord.xy), 0).r * (1.0 + 1e-6)) discard;
    out_distance = d;
    gl_FragDepth = clamp(d * depth_scale, 0.0, 1.0);  // linear: 24 bits over the object's reach
}
