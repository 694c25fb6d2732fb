// The BSDF of a shading point (numpy twin: fsgl/materials/bsdf.py, which says why it is
// shaped so): f·cos, sampling with its weight f·cos/pdf, and the pdf, for every material
// kind (MATERIAL_DIFFUSE, _CONDUCTOR, _PBR, _SPECULAR_GLOSSINESS). Every kind is a Lambertian lobe of colour
// bsdf_diffuse_color and a GGX lobe of Fresnel bsdf_fresnel; u.x chooses the lobe with
// probability s.diffuse_probability, and the pdf is the mixture's. Estimators see these
// three functions (fs-mis's glossy scan also bsdf_sample's parts, to share a row's and a
// column's work); all three go through bsdf_glossy_eval_local, which computes f·cos and the
// pdf at once in the shading frame from bsdf_prepare's per-pixel constants of the lobe.
// GLOSSY_MATERIALS = 0 (a scene of diffuse objects only) compiles the Lambertian alone.
// Needs surface.glsl, common/hemisphere.glsl, ggx.glsl.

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

// A world direction in the shading frame (tangent, bitangent, normal).
vec3 bsdf_to_local(Surface s, vec3 w) {
    return vec3(dot(w, s.tangent), dot(w, s.bitangent), dot(w, s.normal));
}

// Visible-normal sampling's frame for wo (bsdf_prepare's).
VisibleFrame bsdf_visible_frame(Surface s) {
    return VisibleFrame(s.visible_vh, s.visible_t1, s.visible_t2);
}

// The half vector of wi and wo, both in the shading frame.
vec3 bsdf_half_vector(Surface s, vec3 wi_local) {
    vec3 h = wi_local + s.wo_local;
    float length2 = dot(h, h);
    return length2 > 0.0 ? h * inversesqrt(length2) : vec3(0.0, 0.0, 1.0);
}

// The GGX lobe's density of a reflection about a microfacet normal of cosine cos_h, drawn
// through the visible normals.
float bsdf_glossy_pdf(Surface s, float cos_h) {
    return s.view_masking * ggx_ndf(cos_h, s.alpha) / (4.0 * s.wo_local.z);
}

// A glossy kind's f·cos and the mixture's density of drawing wi, at once (they share the
// half vector, D and the view's G1); wi in the shading frame, 0 and 0 below the normal.
vec3 bsdf_glossy_eval_local(Surface s, vec3 wi, out float pdf) {
    float cos_i = wi.z;
    pdf = 0.0;
    if (cos_i <= 0.0) return vec3(0.0);
    vec3 h = bsdf_half_vector(s, wi);
    float cos_d = clamp(dot(h, s.wo_local), 0.0, 1.0);
    float glossy = bsdf_glossy_pdf(s, h.z);  // = D G1(wo) / (4 cos_o)
    pdf = s.diffuse_probability * cos_i * INV_PI + (1.0 - s.diffuse_probability) * glossy;
    return bsdf_diffuse_color(s, cos_d) * (cos_i * INV_PI) + bsdf_fresnel(s, cos_d) * (glossy * ggx_g1(cos_i, s.alpha));
}
#endif

// The per-pixel constants of a Surface whose material read_surface has just filled in.
void bsdf_prepare(inout Surface s) {
#if GLOSSY_MATERIALS
    s.diffuse_probability = bsdf_diffuse_probability(s);
    s.wo_local = bsdf_to_local(s, s.wo);
    s.view_masking = ggx_g1(s.wo_local.z, s.alpha);
    VisibleFrame visible = ggx_visible_frame(s.wo_local, s.alpha);
    s.visible_vh = visible.vh;
    s.visible_t1 = visible.t1;
    s.visible_t2 = visible.t2;
#else
    s.diffuse_probability = 1.0;
#endif
}

// f(wo, wi) · cos_i; 0 below the shading normal.
vec3 bsdf_eval(Surface s, vec3 wi) {
#if GLOSSY_MATERIALS
    if (s.kind != MATERIAL_DIFFUSE) {
        float pdf;
        return bsdf_glossy_eval_local(s, bsdf_to_local(s, wi), pdf);
    }
#endif
    return s.color * (max(0.0, dot(s.normal, wi)) * INV_PI);
}

// The mixture's solid-angle density of drawing wi.
float bsdf_pdf(Surface s, vec3 wi) {
#if GLOSSY_MATERIALS
    if (s.kind != MATERIAL_DIFFUSE) {
        float pdf;
        bsdf_glossy_eval_local(s, bsdf_to_local(s, wi), pdf);
        return pdf;
    }
#endif
    return max(0.0, dot(s.normal, wi)) * INV_PI;
}

#if GLOSSY_MATERIALS
// bsdf_sample inverted, lobe by lobe (numpy twin: fsgl.materials.bsdf.primary_preimages):
// the Lambertian lobe's primary sample of wi and its share of wi's density, p_d cos/pi,
// and the GGX lobe's, (1 - p_d) pdf_ggx (0 where it cannot reach wi).
void bsdf_preimages(Surface s, vec3 wi, out vec2 u_diffuse, out float diffuse_density,
                    out vec2 u_glossy, out float glossy_density) {
    vec3 li = bsdf_to_local(s, wi);
    float p_d = s.diffuse_probability;
    float azimuth = atan(li.y, li.x) / TWO_PI;
    u_diffuse = vec2(p_d * clamp(1.0 - li.z * li.z, 0.0, 1.0), azimuth < 0.0 ? azimuth + 1.0 : azimuth);
    diffuse_density = li.z > 0.0 ? p_d * li.z * INV_PI : 0.0;
    u_glossy = vec2(0.0);
    glossy_density = 0.0;
    if (p_d < 1.0 && li.z > 0.0) {
        vec3 lh = bsdf_half_vector(s, li);
        vec2 u = ggx_visible_normal_primary(bsdf_visible_frame(s), lh, s.alpha);
        u_glossy = vec2(p_d + (1.0 - p_d) * u.x, u.y);
        glossy_density = (1.0 - p_d) * bsdf_glossy_pdf(s, lh.z);
    }
}

// A glossy kind's direction in the shading frame from a lobe's primary sample v (v.x
// rescaled to the chosen lobe's [0, 1)), given as the point p = sqrt(v.x) (cos 2 pi v.y,
// sin 2 pi v.y) of the unit disc that both lobes start from and z = sqrt(1 - v.x): the
// cosine warp's (p, z) for the Lambertian lobe, the reflection about the visible normal at p
// for the GGX lobe. fs-mis's glossy scan passes its own p (a column's azimuth turned).
vec3 bsdf_glossy_direction_local(Surface s, bool diffuse, vec2 p, float z) {
    return diffuse ? vec3(p, z) : reflect(-s.wo_local, ggx_visible_normal_at(bsdf_visible_frame(s), p.x, p.y, s.alpha));
}

// u.x's lobe, and u.x rescaled to the lobe's [0, 1).
bool bsdf_lobe_of(Surface s, float u1, out float v1) {
    float p_d = s.diffuse_probability;
    bool diffuse = u1 < p_d;
    v1 = min(diffuse ? u1 / p_d : (u1 - p_d) / (1.0 - p_d), BELOW_ONE);
    return diffuse;
}
#endif

// The direction wi of primary sample u in [0, 1)^2 and its pdf; returns f·cos/pdf (the
// albedo exactly for a diffuse surface, whose wi is the cosine warp of u), 0 where pdf = 0.
vec3 bsdf_sample(Surface s, vec2 u, out vec3 wi, out float pdf) {
#if GLOSSY_MATERIALS
    if (s.kind != MATERIAL_DIFFUSE) {
        float v1;
        bool diffuse = bsdf_lobe_of(s, u.x, v1);
        vec3 disc = cosine_warp(vec2(v1, u.y));  // (p, z) as bsdf_glossy_direction_local takes them
        vec3 local = bsdf_glossy_direction_local(s, diffuse, disc.xy, disc.z);
        wi = to_world(local, s.tangent, s.bitangent, s.normal);
        vec3 f = bsdf_glossy_eval_local(s, local, pdf);
        return pdf > 0.0 ? f / pdf : vec3(0.0);
    }
#endif
    wi = to_world(cosine_warp(u), s.tangent, s.bitangent, s.normal);
    pdf = max(0.0, dot(s.normal, wi)) * INV_PI;
    return s.color;
}
