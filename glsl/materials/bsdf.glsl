// The BSDF of a shading point (numpy twin: fsgl/materials/bsdf.py, which says why it is
// shaped so): f·cos, sampling with its weight f·cos/pdf, and the pdf, for every material
// kind (MATERIAL_DIFFUSE, _CONDUCTOR, _PBR, _SPECULAR_GLOSSINESS). Every kind is a Lambertian lobe of colour
// bsdf_diffuse_color and a GGX lobe of Fresnel bsdf_fresnel; u.x chooses the lobe with
// probability s.diffuse_probability, and the pdf is the mixture's. Estimators see only
// these three functions. GLOSSY_MATERIALS = 0 (a scene of diffuse objects only) compiles
// the Lambertian alone. Needs surface.glsl, common/hemisphere.glsl, ggx.glsl.

float schlick_weight(float cos_d) {
    float x = 1.0 - clamp(cos_d, 0.0, 1.0);
    float x2 = x * x;
    return x2 * x2 * x;
}

#if GLOSSY_MATERIALS
vec3 bsdf_fresnel(Surface s, float cos_d) {
    if (s.kind == MATERIAL_CONDUCTOR) return s.color;
    vec3 f0 = s.kind == MATERIAL_SPECULAR_GLOSSINESS ? s.specular : DIELECTRIC_F0 + (s.color - DIELECTRIC_F0) * s.metallic;
    return f0 + (1.0 - f0) * schlick_weight(cos_d);
}

// f = this / pi: the albedo; pbr: (1 - metallic)(1 - F_dielectric(wo·h)) base;
// specular-glossiness: (1 - F(wo·h)) c_diff; conductor: 0.
vec3 bsdf_diffuse_color(Surface s, float cos_d) {
    if (s.kind == MATERIAL_DIFFUSE) return s.color;
    if (s.kind == MATERIAL_CONDUCTOR) return vec3(0.0);
    if (s.kind == MATERIAL_SPECULAR_GLOSSINESS) return (1.0 - bsdf_fresnel(s, cos_d)) * s.color;
    float dielectric = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * schlick_weight(cos_d);
    return (1.0 - s.metallic) * (1.0 - dielectric) * s.color;
}

// p_d: 1 diffuse, 0 conductor; pbr: the lobes' weights at h = n, by luminance.
float bsdf_diffuse_probability(Surface s) {
    if (s.kind == MATERIAL_DIFFUSE || s.kind == MATERIAL_CONDUCTOR) return s.kind == MATERIAL_DIFFUSE ? 1.0 : 0.0;
    float cos_o = dot(s.normal, s.wo);
    float diffuse = luminance(bsdf_diffuse_color(s, cos_o));
    float specular = luminance(bsdf_fresnel(s, cos_o));
    return diffuse + specular > 0.0 ? diffuse / (diffuse + specular) : 0.0;
}

vec3 bsdf_half_vector(Surface s, vec3 wi) {
    vec3 h = wi + s.wo;
    float length2 = dot(h, h);
    return length2 > 0.0 ? h * inversesqrt(length2) : s.normal;
}
#endif

// f(wo, wi) · cos_i; 0 below the shading normal.
vec3 bsdf_eval(Surface s, vec3 wi) {
    float cos_i = dot(s.normal, wi);
    if (cos_i <= 0.0) return vec3(0.0);
#if GLOSSY_MATERIALS
    if (s.kind != MATERIAL_DIFFUSE) {
        vec3 h = bsdf_half_vector(s, wi);
        float cos_d = clamp(dot(h, s.wo), 0.0, 1.0);
        float cos_o = dot(s.normal, s.wo);
        float microfacet = ggx_ndf(dot(h, s.normal), s.alpha) * ggx_g1(cos_o, s.alpha)
                         * ggx_g1(cos_i, s.alpha) / (4.0 * cos_o);
        return bsdf_diffuse_color(s, cos_d) * (cos_i * INV_PI) + bsdf_fresnel(s, cos_d) * microfacet;
    }
#endif
    return s.color * (cos_i * INV_PI);
}

// The mixture's solid-angle density of drawing wi.
float bsdf_pdf(Surface s, vec3 wi) {
    float cos_i = dot(s.normal, wi);
    if (cos_i <= 0.0) return 0.0;
    float density = s.diffuse_probability * cos_i * INV_PI;
#if GLOSSY_MATERIALS
    if (s.diffuse_probability < 1.0) {
        vec3 h = bsdf_half_vector(s, wi);
        density += (1.0 - s.diffuse_probability) * ggx_reflection_pdf(dot(s.normal, s.wo), dot(h, s.normal), s.alpha);
    }
#endif
    return density;
}

#if GLOSSY_MATERIALS
// bsdf_sample inverted, lobe by lobe (numpy twin: fsgl.materials.bsdf.primary_preimages):
// the Lambertian lobe's primary sample of wi and its share of wi's density, p_d cos/pi,
// and the GGX lobe's, (1 - p_d) pdf_ggx (0 where it cannot reach wi).
void bsdf_preimages(Surface s, vec3 wi, out vec2 u_diffuse, out float diffuse_density,
                    out vec2 u_glossy, out float glossy_density) {
    vec3 li = vec3(dot(wi, s.tangent), dot(wi, s.bitangent), dot(wi, s.normal));
    float p_d = s.diffuse_probability;
    float azimuth = atan(li.y, li.x) / TWO_PI;
    u_diffuse = vec2(p_d * clamp(1.0 - li.z * li.z, 0.0, 1.0), azimuth < 0.0 ? azimuth + 1.0 : azimuth);
    diffuse_density = li.z > 0.0 ? p_d * li.z * INV_PI : 0.0;
    u_glossy = vec2(0.0);
    glossy_density = 0.0;
    if (p_d < 1.0 && li.z > 0.0) {
        vec3 lo = vec3(dot(s.wo, s.tangent), dot(s.wo, s.bitangent), dot(s.wo, s.normal));
        vec3 h = bsdf_half_vector(s, wi);
        vec3 lh = vec3(dot(h, s.tangent), dot(h, s.bitangent), dot(h, s.normal));
        vec2 u = ggx_visible_normal_primary(lo, lh, s.alpha);
        u_glossy = vec2(p_d + (1.0 - p_d) * u.x, u.y);
        glossy_density = (1.0 - p_d) * ggx_reflection_pdf(lo.z, lh.z, s.alpha);
    }
}
#endif

// The direction wi of primary sample u in [0, 1)^2 and its pdf; returns f·cos/pdf (the
// albedo exactly for a diffuse surface, whose wi is the cosine warp of u), 0 where pdf = 0.
vec3 bsdf_sample(Surface s, vec2 u, out vec3 wi, out float pdf) {
#if GLOSSY_MATERIALS
    if (s.kind != MATERIAL_DIFFUSE) {
        float p_d = s.diffuse_probability;
        bool diffuse = u.x < p_d;
        vec2 v = vec2(min(diffuse ? u.x / p_d : (u.x - p_d) / (1.0 - p_d), BELOW_ONE), u.y);
        vec3 local;
        if (diffuse) {
            local = cosine_warp(v);
        } else {
            vec3 wo = vec3(dot(s.wo, s.tangent), dot(s.wo, s.bitangent), dot(s.wo, s.normal));
            local = reflect(-wo, ggx_sample_visible_normal(wo, v, s.alpha));
        }
        wi = to_world(local, s.tangent, s.bitangent, s.normal);
        pdf = bsdf_pdf(s, wi);
        return pdf > 0.0 ? bsdf_eval(s, wi) / pdf : vec3(0.0);
    }
#endif
    wi = to_world(cosine_warp(u), s.tangent, s.bitangent, s.normal);
    pdf = max(0.0, dot(s.normal, wi)) * INV_PI;
    return s.color;
}
