// The shading point read from the G-buffer, and its visibility query.
// Needs visibility/visibility.glsl (occluded) and common/camera.glsl (to_camera). The targets and their channels:
// fsgl/passes/gbuffer_layout.py; their texture units: fsgl/gl/bindings.py.
uniform sampler2D gbuffer_position;   // xyz, w = 1 where covered
uniform sampler2D gbuffer_normal;     // xyz shading normal, w = view depth
uniform sampler2D gbuffer_albedo;     // rgb the material's colour
uniform sampler2D gbuffer_geometric;  // xyz geometric normal, w = object index
uniform sampler2D gbuffer_material;   // metallic, GGX alpha, kind, shadow offset
uniform sampler2D gbuffer_emission;   // rgb emitted radiance
uniform sampler2D gbuffer_specular;   // rgb specular-glossiness F0

struct Surface {
    vec3 position;
    vec3 normal;      // shading normal, in the geometric normal's hemisphere
    vec3 geometric;   // geometric normal, toward the viewer
    float shadow_offset;  // how far an exact shadow ray starts off the triangle, along geometric
    vec3 tangent, bitangent;
    vec3 wo;          // to the eye, at least VIEW_MIN_COS with the shading normal
    // The material (fsgl.materials.BsdfParams), evaluated by materials/bsdf.glsl.
    int kind;         // MATERIAL_DIFFUSE, _CONDUCTOR, _PBR or _SPECULAR_GLOSSINESS
    vec3 color;       // albedo, conductor specular, pbr base colour or specular-glossiness c_diff
    float metallic;
    vec3 specular;    // specular-glossiness F0
    float alpha;      // GGX alpha
    vec3 emission;
    float diffuse_probability;  // of the Lambertian lobe in BSDF sampling
    // What the GGX lobe's every evaluation needs of wo, once a pixel (bsdf_prepare; in
    // glossy programs only): wo in the shading frame, Smith's G1 there, visible-normal
    // sampling's frame.
    vec3 wo_local;
    float view_masking;
    vec3 visible_vh, visible_t1, visible_t2;  // a VisibleFrame's (ggx_visible_frame), flat: a
                                              // struct in a struct slowed llvmpipe down
};

// The view direction bent toward n to a cosine of at least VIEW_MIN_COS: an interpolated or
// mapped shading normal may face away from the eye (fsgl.materials.bsdf.Bsdf.at).
vec3 view_direction(vec3 to_eye, vec3 n) {
    vec3 wo = normalize(to_eye);
    float c = dot(wo, n);
    return c < VIEW_MIN_COS ? normalize(wo + (VIEW_MIN_COS - c) * n) : wo;
}

void bsdf_prepare(inout Surface s);  // materials/bsdf.glsl

bool read_surface(ivec2 texel, out Surface s) {
    vec4 p = texelFetch(gbuffer_position, texel, 0);
    if (p.w == 0.0) return false;
    s.position = p.xyz;
    s.normal = normalize(texelFetch(gbuffer_normal, texel, 0).xyz);
    vec3 g = texelFetch(gbuffer_geometric, texel, 0).xyz;
    s.geometric = dot(g, g) > 0.0 ? g : s.normal;  // degenerate triangle: trust the shading normal
    orthonormal_frame(s.normal, s.tangent, s.bitangent);
    s.wo = view_direction(to_camera(s.position), s.normal);
    s.color = texelFetch(gbuffer_albedo, texel, 0).rgb;
    vec4 m = texelFetch(gbuffer_material, texel, 0);
    s.metallic = m.x;
    s.alpha = m.y;
    s.kind = int(m.z);
    s.shadow_offset = m.w;
    s.emission = texelFetch(gbuffer_emission, texel, 0).rgb;
    s.specular = s.kind == MATERIAL_SPECULAR_GLOSSINESS ? texelFetch(gbuffer_specular, texel, 0).rgb : vec3(0.0);
    bsdf_prepare(s);
    return true;
}

// v(x, w): 1 if the environment is seen from the surface in direction w. Directions
// below the geometric surface are blocked by the surface itself.
float visibility(Surface s, vec3 w) {
    if (dot(s.geometric, w) <= 0.0) return 0.0;
    return occluded(s.position, s.geometric, s.shadow_offset, w) ? 0.0 : 1.0;
}
