// Punctual lights (fsgl/lights.py, whose `irradiance` is the numpy twin): each of the
// LIGHT_COUNT lights adds f·cos · E · v toward it, exactly (one direction, no sampling).
// Needs surface.glsl (Surface), materials/bsdf.glsl (bsdf_eval), visibility/visibility.glsl.
#if LIGHT_COUNT > 0
// Keep in sync with fsgl/lights.py (LIGHT_RECORD, LIGHT_KINDS, Light.record).
#define LIGHT_RECORD 4
#define LIGHT_DIRECTIONAL 0
#define LIGHT_SPOT 2

// Per light: [0] position, kind; [1] unit direction it shines along, range (0: none);
// [2] color x intensity; [3] spot cone scale and offset (glTF's).
layout(std430, binding = BINDING_LIGHTS) readonly buffer Lights { vec4 light_records[]; };

vec3 punctual_light(Surface s, int k) {
    vec4 r0 = light_records[LIGHT_RECORD * k];
    vec4 r1 = light_records[LIGHT_RECORD * k + 1];
    vec3 radiant = light_records[LIGHT_RECORD * k + 2].rgb;
    int kind = int(r0.w);
    vec3 wi;
    float distance, falloff;
    if (kind == LIGHT_DIRECTIONAL) {
        wi = -r1.xyz;
        distance = UNLIMITED;
        falloff = 1.0;
    } else {
        vec3 offset = r0.xyz - s.position;
        distance = length(offset);
        if (!(distance > 0.0)) return vec3(0.0);  // the light on the surface: no direction
        wi = offset / distance;
        falloff = 1.0 / (distance * distance);
        if (r1.w > 0.0) {
            float ratio = distance / r1.w;
            falloff *= clamp(1.0 - ratio * ratio * ratio * ratio, 0.0, 1.0);
        }
        if (kind == LIGHT_SPOT) {
            vec2 cone = light_records[LIGHT_RECORD * k + 3].xy;
            float s_cone = clamp(-dot(wi, r1.xyz) * cone.x + cone.y, 0.0, 1.0);
            falloff *= s_cone * s_cone;
        }
    }
    if (falloff <= 0.0 || dot(s.geometric, wi) <= 0.0) return vec3(0.0);  // below the surface
    vec3 f_cos = bsdf_eval(s, wi);
    if (all(equal(f_cos, vec3(0.0)))) return vec3(0.0);  // no shadow ray where nothing comes back
    return occluded_within(s.position, s.geometric, s.shadow_offset, wi, distance) ? vec3(0.0) : f_cos * radiant * falloff;
}
#endif

// The sum over the scene's lights (0 without any: LIGHT_COUNT 0 compiles none of this).
vec3 punctual_lights(Surface s) {
    vec3 sum = vec3(0.0);
#if LIGHT_COUNT > 0
    for (int k = 0; k < LIGHT_COUNT; ++k) sum += punctual_light(s, k);
#endif
    return sum;
}
