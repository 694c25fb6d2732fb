// The material of the object being drawn (fsgl/passes/gbuffer_materials.py): its BSDF
// parameters (fsgl.materials.BsdfParams) times its textures, sampled at the fragment's
// texture coordinates (glTF's: (0, 0) the image's top left), and its normal map. Needs
// footprint.glsl.
uniform int material_kind;
uniform vec3 material_color;
uniform float material_metallic;
uniform float material_alpha;       // GGX alpha where no texture changes the roughness
uniform float material_roughness;   // pbr: the factor a metallic-roughness texture multiplies
uniform vec3 material_specular;     // specular-glossiness: the factors its texture (in the
uniform float material_glossiness;  // metallic-roughness slot, sRGB there) multiplies
uniform vec3 material_emission;
uniform float material_normal_scale;
uniform bool material_unlit;        // KHR_materials_unlit: the colour is emitted (vertex colours too)
uniform uint material_mirrored;     // bit 2 slot + axis: that axis wraps mirrored
uniform uint material_uv_sets;      // bit slot: it reads texture coordinate set 1 (Texture.uv_set)
uniform mat3 material_uv_transform[TEXTURE_SLOT_COUNT];  // per slot: KHR_texture_transform's T·R·S (identity where none)
// The slots of fsgl.materials.TEXTURE_SLOTS, whose indices are the TEXTURE_SLOT_<NAME> defines
// (TEXTURE_SLOT_DEFINES); sRGB ones are decoded by the driver.
uniform sampler2D material_color_texture;
uniform sampler2D material_metallic_roughness_texture;
uniform sampler2D material_normal_texture;
uniform sampler2D material_emission_texture;

// The mean of the image over the footprint (axes dx, dy about st): up to MAX_ANISOTROPY
// trilinear probes spread along its major axis, each with the level of detail of its share
// of it and of the minor axis (the classic approximation of an elliptical filter). The
// driver's own anisotropic filter stays off: llvmpipe's takes its footprint from implicit
// derivatives and ignores textureGrad's. Axes of mirrored wraps fold per probe.
#define MAX_ANISOTROPY 16
vec4 anisotropic_texture(sampler2D image, vec2 st, vec2 dx, vec2 dy, bvec2 mirror) {
    vec2 texels = vec2(textureSize(image, 0));
    if (texels.x * texels.y == 1.0) return texelFetch(image, ivec2(0), 0);  // a 1x1 texture: its texel
    bool x_major = dot(dx * texels, dx * texels) >= dot(dy * texels, dy * texels);
    vec2 major = x_major ? dx : dy;
    vec2 minor = x_major ? dy : dx;
    float ratio = length(major * texels) / max(length(minor * texels), 1e-8);
    int probes = int(clamp(ceil(ratio), 1.0, float(MAX_ANISOTROPY)));
    vec2 step = major / float(probes);
    vec4 sum = vec4(0.0);
    for (int i = 0; i < probes; ++i) {
        vec2 p = st + step * (float(i) + 0.5 - 0.5 * float(probes));
        sum += textureGrad(image, mix(p, 1.0 - abs(mod(p, 2.0) - 1.0), mirror), step, minor);
    }
    return sum / float(probes);
}

// Whether this program variant reads slot `slot`'s texture: MATERIAL_TEXTURES has bit k
// for slot k where the objects drawn with it read that texture (fsgl/passes/gbuffer.py
// builds a variant per set of slots; a normal map also needs the mesh's tangents). A slot
// that it leaves out reads as white without a lookup: llvmpipe would run the lookup,
// masked, for every fragment, however a uniform branched around it.
bool material_reads(int slot) {
    return ((MATERIAL_TEXTURES >> slot) & 1) != 0;
}

// A slot's texel at the point, in the coordinate set it reads, its transform applied,
// mirrored where its wrap mode says (the texture itself clamps there), filtered over the
// footprint (footprint.glsl), which goes through the transform too: anisotropic_texture.
vec4 material_texture(sampler2D image, int slot, TexturePoints points) {
    if (!material_reads(slot)) return vec4(1.0);
    TexturePoint at = ((material_uv_sets >> uint(slot)) & 1u) != 0u ? points.set1 : points.set0;
    mat3 transform = material_uv_transform[slot];
    mat2 linear = mat2(transform);
    bvec2 mirror = bvec2((material_mirrored >> uint(2 * slot)) & 1u, (material_mirrored >> uint(2 * slot + 1)) & 1u);
    return anisotropic_texture(image, (transform * vec3(at.uv, 1.0)).xy, linear * at.dx, linear * at.dy, mirror);
}

struct MaterialSample {
    vec3 color;
    float metallic;
    float alpha;
    vec3 emission;
    vec3 specular;  // specular-glossiness F0, 0 for the other kinds
};

MaterialSample material_at(TexturePoints at) {
    MaterialSample m;
    m.color = material_color * material_texture(material_color_texture, TEXTURE_SLOT_COLOR, at).rgb;
    m.metallic = material_metallic;
    m.alpha = material_alpha;
    m.specular = vec3(0.0);
    if (material_kind == MATERIAL_SPECULAR_GLOSSINESS) {
        // material_color is the diffuse factor here: c_diff = diffuse (1 - max(specular)).
        vec4 sg = material_texture(material_metallic_roughness_texture, TEXTURE_SLOT_METALLIC_ROUGHNESS, at);
        m.specular = material_specular * sg.rgb;
        float rough = 1.0 - material_glossiness * sg.a;
        m.alpha = max(GGX_ALPHA_MIN, rough * rough);
        m.color *= 1.0 - max(m.specular.r, max(m.specular.g, m.specular.b));
    } else if (material_reads(TEXTURE_SLOT_METALLIC_ROUGHNESS)) {
        vec4 mr = material_texture(material_metallic_roughness_texture, TEXTURE_SLOT_METALLIC_ROUGHNESS, at);
        float roughness = material_roughness * mr.g;
        m.metallic = material_metallic * mr.b;
        m.alpha = max(GGX_ALPHA_MIN, roughness * roughness);
    }
    m.emission = material_emission * material_texture(material_emission_texture, TEXTURE_SLOT_EMISSION, at).rgb;
    return m;
}

// The interpolated vertex normal n turned by the normal map (tangent space, glTF's: +y
// along the bitangent w·cross(n, t)); n itself without a map or a usable tangent.
vec3 mapped_normal(vec3 n, vec4 tangent, TexturePoints at) {
    if (!material_reads(TEXTURE_SLOT_NORMAL)) return n;
    vec3 t = tangent.xyz - dot(n, tangent.xyz) * n;
    if (dot(t, t) < 1e-12 || dot(n, n) < 1e-12) return n;
    n = normalize(n);
    t = normalize(t);
    vec3 b = (tangent.w < 0.0 ? -1.0 : 1.0) * cross(n, t);
    vec3 m = material_texture(material_normal_texture, TEXTURE_SLOT_NORMAL, at).xyz * 2.0 - 1.0;
    m.xy *= material_normal_scale;
    return m.x * t + m.y * b + m.z * n;
}
