#version 430
// Float render targets; w of the position target marks covered pixels.
// Surfaces are two-sided: the geometric normal faces the viewer, the shading normal lies in its
// hemisphere (shading_normal.glsl, docs/conventions.md 5).
uniform int primitive_base;  // the draw's first triangle: gl_PrimitiveID restarts per draw
uniform bool vertex_colored; // whether the object's mesh has vertex colours (v_color)

#include "../common/random.glsl"
#include "../common/camera.glsl"
#include "shading_normal.glsl"
#include "footprint.glsl"
#include "material.glsl"
#include "coverage.glsl"

// One geometric normal per triangle, indexed by gl_PrimitiveID (exact, unlike dFdx);
// w holds the triangle's object index (fsgl/passes/gbuffer.py).
layout(std430, binding = BINDING_FACE_NORMALS) readonly buffer FaceNormals { vec4 face_normals[]; };
// How far an `exact` shadow ray starts off each triangle (fsgl.geometry.shadow_offsets).
layout(std430, binding = BINDING_FACE_OFFSETS) readonly buffer FaceOffsets { float face_offsets[]; };

in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
in vec2 v_uv1;
in vec4 v_tangent;
in vec4 v_color;
in float v_view_depth;

// The targets' locations and channels: fsgl/passes/gbuffer_layout.py (GBUFFER_LOCATION_*).
layout(location = GBUFFER_LOCATION_POSITION) out vec4 out_position;    // xyz world position, w = 1 (coverage)
layout(location = GBUFFER_LOCATION_NORMAL) out vec4 out_normal;        // xyz shading normal, w = view depth
layout(location = GBUFFER_LOCATION_ALBEDO) out vec4 out_albedo;        // rgb the material's colour
layout(location = GBUFFER_LOCATION_GEOMETRIC) out vec4 out_geometric;  // xyz geometric normal, w = object index
layout(location = GBUFFER_LOCATION_MATERIAL) out vec4 out_material;    // metallic, alpha, kind, shadow offset
layout(location = GBUFFER_LOCATION_EMISSION) out vec4 out_emission;    // rgb emitted radiance
layout(location = GBUFFER_LOCATION_SPECULAR) out vec4 out_specular;    // rgb specular-glossiness F0

void main() {
    vec4 face = face_normals[primitive_base + gl_PrimitiveID];
    // Before any discard or branch: footprints take derivatives.
    TexturePoints at = TexturePoints(footprint(v_uv, v_position, face.xyz), footprint(v_uv1, v_position, face.xyz));
#if ALPHA_MATERIALS
    if (!covered(at, vertex_colored ? v_color.a : 1.0, primitive_base + gl_PrimitiveID)) discard;
#endif
    vec3 to_eye = to_camera(v_position);
    vec3 ng = facing_geometric(face.xyz, to_eye);
    vec3 ns = shading_normal(mapped_normal(v_normal, v_tangent, at), ng, to_eye);
    MaterialSample m = material_at(at);
    out_position = vec4(v_position, 1.0);
    out_normal = vec4(ns, v_view_depth);
    vec3 tint = vertex_colored ? v_color.rgb : vec3(1.0);
    out_albedo = vec4(m.color * tint, 1.0);  // vertex colours tint the material's colour
    out_geometric = vec4(ng, face.w);
    out_material = vec4(m.metallic, m.alpha, float(material_kind), face_offsets[primitive_base + gl_PrimitiveID]);
    out_emission = vec4(material_unlit ? m.emission * tint : m.emission, 0.0);
    out_specular = vec4(m.specular, 0.0);
}
