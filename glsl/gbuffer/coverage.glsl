// glTF's alpha for the camera (fsgl.materials.Pbr, docs/conventions.md 5 "Alpha"): the
// fragment of a "mask" surface is kept where its coverage a >= the cutoff, that of a
// "blend" surface with probability a (stochastic transparency: each G-buffer pass, i.e.
// each sub-pixel position, decides anew, so the pixel's positions average to the blend).
// Needs material.glsl and common/random.glsl. ALPHA_MATERIALS 0 (no such surface in the
// scene) compiles none of it, so that an opaque scene keeps the early depth test.
#if ALPHA_MATERIALS
uniform uint material_alpha_mode;   // ALPHA_OPAQUE, ALPHA_MASK or ALPHA_BLEND
uniform float material_alpha_cutoff;
uniform float material_base_alpha;
uniform uint coverage_seed;         // per G-buffer pass (fsgl/passes/gbuffer.py)

// Whether the surface covers this fragment; `vertex_alpha` the vertex colour's alpha.
bool covered(TexturePoints at, float vertex_alpha, int primitive) {
    if (material_alpha_mode == ALPHA_OPAQUE) return true;
    float a = material_base_alpha * vertex_alpha * material_texture(material_color_texture, TEXTURE_SLOT_COLOR, at).a;
    if (material_alpha_mode == ALPHA_MASK) return a >= material_alpha_cutoff;
    // One number per pixel, pass and triangle: two blended layers decide independently.
    uint state = seed_for(uvec2(gl_FragCoord.xy), coverage_seed, STREAM_COVERAGE) ^ uint(primitive);
    return rand01(state) < a;
}
#endif
