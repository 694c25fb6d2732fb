// The shading point read from the G-buffer, and its visibility query.
// Needs visibility/visibility.glsl (occluded). The targets and their channels:
// fsgl/passes/gbuffer_layout.py; their texture units: fsgl/gl/bindings.py.
uniform sampler2D gbuffer_position;   // xyz, w = 1 where covered
uniform sampler2D gbuffer_normal;     // xyz shading normal, w = view depth
uniform sampler2D gbuffer_albedo;     // rgb albedo
uniform sampler2D gbuffer_geometric;  // xyz geometric normal, w = object index

struct Surface {
    vec3 position;
    vec3 normal;      // shading normal, in the geometric normal's hemisphere
    vec3 geometric;   // geometric normal, toward the viewer
    vec3 albedo;
    vec3 tangent, bitangent;
};

bool read_surface(ivec2 texel, out Surface s) {
    vec4 p = texelFetch(gbuffer_position, texel, 0);
    if (p.w == 0.0) return false;
    s.position = p.xyz;
    s.normal = normalize(texelFetch(gbuffer_normal, texel, 0).xyz);
    vec3 g = texelFetch(gbuffer_geometric, texel, 0).xyz;
    s.geometric = dot(g, g) > 0.0 ? g : s.normal;  // degenerate triangle: trust the shading normal
    s.albedo = texelFetch(gbuffer_albedo, texel, 0).rgb;
    orthonormal_frame(s.normal, s.tangent, s.bitangent);
    return true;
}

// v(x, w): 1 if the environment is seen from the surface in direction w. Directions
// below the geometric surface are blocked by the surface itself.
float visibility(Surface s, vec3 w) {
    if (dot(s.geometric, w) <= 0.0) return 0.0;
    return occluded(s.position, s.geometric, w) ? 0.0 : 1.0;
}
