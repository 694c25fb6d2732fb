// Environment lookup; the twin of fsgl/envmap.py (EnvironmentMap.lookup).
// Direction -> (u, v) as Mitsuba 3's envmap (docs/conventions.md section 3); texels interpolated
// bilinearly by hand with texelFetch, x = u*W - 0.5 (wrapping), y = v*(H-1), because
// hardware filtering on llvmpipe quantises the weights and would not match numpy.
// The map's texels are a buffer texture, texel (column c, row r) at r W + c (fsgl/passes/
// lighting.py: rgba_texture; fsgl/gl/buffer_textures.py says why not a 2D texture).
layout(binding = UNIT_ENV_TEXELS) uniform samplerBuffer env_texels;  // RGBA32F: radiance (already scaled), sampling density
uniform ivec2 env_size;           // (W, H)
uniform mat3 env_world_to_local;  // R_y(-rotation_deg)

vec4 env_texel(int col, int row) {
    return texelFetch(env_texels, row * env_size.x + col);
}

vec2 env_direction_to_uv(vec3 d_local) {
    float u = (d_local.x == 0.0 && d_local.z == 0.0) ? 0.0 : atan(d_local.x, -d_local.z) / TWO_PI;
    u = u < 0.0 ? u + 1.0 : u;
    float v = acos(clamp(d_local.y, -1.0, 1.0)) / PI;
    return vec2(u, v);
}

// The map-frame direction of uv, and sin(theta) there (the solid-angle density's Jacobian:
// env_pdf_uv_to_solid_angle), computed once for both.
vec3 env_uv_to_direction(vec2 uv, out float sin_theta) {
    float phi = TWO_PI * uv.x, theta = PI * uv.y;
    sin_theta = sin(theta);
    return vec3(sin(phi) * sin_theta, cos(theta), -cos(phi) * sin_theta);
}

// Texels interpolated at uv; the rgb of env_texels is the radiance, its
// alpha the sampling density at the texel (glsl/lighting/env_sampling.glsl): both at once.
vec4 env_lookup_uv4(vec2 uv) {
    ivec2 size = env_size;
    float x = uv.x * float(size.x) - 0.5;
    float y = clamp(uv.y * float(size.y - 1), 0.0, float(size.y - 1));
    float x0 = floor(x), y0 = floor(y);
    float fx = x - x0, fy = y - y0;
    int c0 = int(x0) - size.x * int(floor(x0 / float(size.x)));  // wrap into [0, W)
    int c1 = c0 + 1 == size.x ? 0 : c0 + 1;
    int r0 = int(y0), r1 = min(r0 + 1, size.y - 1);
    vec4 top = mix(env_texel(c0, r0), env_texel(c1, r0), fx);
    vec4 bottom = mix(env_texel(c0, r1), env_texel(c1, r1), fx);
    return mix(top, bottom, fy);
}

vec3 env_lookup_uv(vec2 uv) {
    return env_lookup_uv4(uv).rgb;
}

vec3 env_radiance(vec3 dir_world) {
    return env_lookup_uv(env_direction_to_uv(normalize(env_world_to_local * dir_world)));
}

// The map box-averaged to 32 texels around (EnvironmentMap.importance_map): fs-mis's
// importance, so a sun counts in the texel it lies in, not only where a cell centre falls
// on it. Read at the nearest texel: each texel is the average over its own box, so no
// interpolation is needed, and one fetch costs a quarter of a bilinear lookup.
// A buffer texture as env_texels: texel (c, r) at r W + c.
layout(binding = UNIT_ENV_IMPORTANCE) uniform samplerBuffer env_importance;
uniform ivec2 env_importance_size;  // (W, H)

// At unit direction d_local, in the map's frame (env_world_to_local * a world direction).
vec3 env_importance_texel(vec3 d_local) {
    vec2 uv = env_direction_to_uv(d_local);
    ivec2 size = env_importance_size;
    ivec2 texel = min(ivec2(uv * vec2(size)), size - 1);
    return texelFetch(env_importance, texel.y * size.x + texel.x).rgb;
}
