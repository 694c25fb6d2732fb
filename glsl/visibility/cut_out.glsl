// The tables of cut-out surfaces ("mask" and "blend" materials; fsgl/visibility/bvh_alpha.py
// documents them), read where a shadow test meets such a triangle: exact rays at a hit
// (bvh.glsl), the voxeliser at a voxel (voxel/voxelize.comp) and the cube faces at a
// fragment (cube/face.frag). Needs common/atlas.glsl.
#define ALPHA_TRIANGLE_RECORD 3
#define ALPHA_MATERIAL_RECORD 5
layout(std430, binding = BINDING_ALPHA_TRIANGLES) readonly buffer AlphaTriangles { vec4 alpha_triangles[]; };
layout(std430, binding = BINDING_ALPHA_MATERIALS) readonly buffer AlphaMaterials { vec4 alpha_materials[]; };
layout(binding = UNIT_ALPHA_ATLAS) uniform sampler2D alpha_atlas;  // R8, texels of every alpha texture

struct CutOut {
    float coverage;  // base alpha x vertex alpha x texture alpha
    bool mask;       // "mask" (else "blend")
    float cutoff;    // "mask": covered where coverage >= cutoff
};

// Cut-out material record `material` at texture coordinates st, of vertex alpha `vertex_alpha`.
CutOut cut_out_of(int material, float vertex_alpha, vec2 st) {
    int m = ALPHA_MATERIAL_RECORD * material;
    vec4 mode = alpha_materials[m];  // mode, cutoff, base alpha, has a texture
    float a = mode.z * vertex_alpha;
    if (mode.w != 0.0) {
        a *= atlas_lookup(alpha_atlas, alpha_materials[m + 1], alpha_materials[m + 2], alpha_materials[m + 3],
                          alpha_materials[m + 4], st).r;
    }
    return CutOut(a, mode.x == float(ALPHA_MASK), mode.y);
}

// Cut-out triangle record `record` at barycentric weights uv (of its corners 1 and 2).
CutOut cut_out_at(int record, vec2 uv) {
    vec4 t0 = alpha_triangles[ALPHA_TRIANGLE_RECORD * record];
    vec4 t1 = alpha_triangles[ALPHA_TRIANGLE_RECORD * record + 1];
    vec3 corner_alpha = alpha_triangles[ALPHA_TRIANGLE_RECORD * record + 2].xyz;
    vec3 w = vec3(1.0 - uv.x - uv.y, uv);
    return cut_out_of(int(t1.z), dot(w, corner_alpha), w.x * t0.xy + w.y * t0.zw + w.z * t1.xy);
}

// Whether that counts as covered where a surface is all or nothing (a voxel, a cube map
// texel): "mask" at the cutoff, "blend" at one half.
bool cut_out_covers(CutOut c) {
    return c.coverage >= (c.mask ? c.cutoff : 0.5);
}
