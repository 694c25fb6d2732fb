// One image of an atlas (fsgl/texture_atlas.py): its texel at texture coordinates st
// (glTF's: (0, 0) the image's top left), wrapped as its sampler says and bilinear at the
// base level, texel centres at .5, as the G-buffer's sampler reads it there.
//   place: (x, y, width, height) of the image in the atlas; wrap: WRAP_CODES per axis,
//   0 repeat, 1 clamp_to_edge, 2 mirrored_repeat.

// Texel index i of an image n texels long, wrapped (mirrored_repeat is folded in texture
// coordinates first: its texels then clamp).
int atlas_wrap(int i, int n, float code) {
    return code == 0.0 ? ((i % n) + n) % n : clamp(i, 0, n - 1);
}

vec4 atlas_texel(sampler2D atlas, vec4 place, vec2 wrap, vec2 st) {
    st = mix(st, 1.0 - abs(mod(st, 2.0) - 1.0), equal(wrap, vec2(2.0)));
    vec2 x = st * place.zw - 0.5;
    ivec2 i0 = ivec2(floor(x));
    vec2 f = x - vec2(i0);
    ivec2 size = ivec2(place.zw), corner = ivec2(place.xy);
    ivec2 lo = ivec2(atlas_wrap(i0.x, size.x, wrap.x), atlas_wrap(i0.y, size.y, wrap.y));
    ivec2 hi = ivec2(atlas_wrap(i0.x + 1, size.x, wrap.x), atlas_wrap(i0.y + 1, size.y, wrap.y));
    vec4 a00 = texelFetch(atlas, corner + lo, 0), a10 = texelFetch(atlas, corner + ivec2(hi.x, lo.y), 0);
    vec4 a01 = texelFetch(atlas, corner + ivec2(lo.x, hi.y), 0), a11 = texelFetch(atlas, corner + hi, 0);
    return mix(mix(a00, a10, f.x), mix(a01, a11, f.x), f.y);
}

// The texel of an image described by fsgl.texture_atlas.sampler_rows -- its place, its wrap
// (.xy) and its texture transform's two rows (.xyz) -- at texture coordinates uv, before
// that transform.
vec4 atlas_lookup(sampler2D atlas, vec4 place, vec4 wrap, vec4 row0, vec4 row1, vec2 uv) {
    vec3 p = vec3(uv, 1.0);
    return atlas_texel(atlas, place, wrap.xy, vec2(dot(row0.xyz, p), dot(row1.xyz, p)));
}
