// `cube` visibility: shadow rays searched against per-object layered distance cube maps
// (distance impostors, Szirmay-Kalos et al. 2005). The atlas, the records and every
// constant here are made by fsgl/visibility/cube.py, whose docstring describes the method.
//
//   bool cube_occluded(origin, w, t_max)   does an impostor surface cross origin + t w,
//                                          0 < t < t_max (w unit length)?
//
// Compiled into every lighting program (visibility.glsl includes all modes); unused, it
// is optimised away with its texture and buffer: texture unit UNIT_CUBE_ATLAS, storage
// binding BINDING_CUBE_OBJECTS (fsgl/gl/bindings.py).

// Keep in sync with fsgl/visibility/cube.py (tests/test_visibility_cube.py checks them).
#define CUBE_RECORD 6
const float CUBE_NO_SURFACE = 1e30;

// Per object, CUBE_RECORD vec4s: [0] c.xyz, atlas x of its block; [1..3] rows of the
// world -> cube rotation, with .w the block's atlas y, r_min and r_max (every surface
// lies at r_min <= |x - c| <= r_max); [4] / [5] the object's box in the cube frame
// (relative to c), lo.xyz / hi.xyz, and [4].w the margin the search grows it by.
layout(std430, binding = BINDING_CUBE_OBJECTS) readonly buffer CubeObjects { vec4 cube_objects[]; };
uniform sampler2D cube_atlas;    // RGBA32F: four distance layers, bilinear filtering
uniform int cube_object_count;
uniform float cube_face_size;    // texels along a face, guard band excluded
uniform int cube_steps;          // march steps over the chord in an object's box
uniform int cube_refine_steps;   // bisections of a sign change
uniform float cube_spread;       // largest (max - min) / min of a 2x2 footprint on a surface
uniform vec2 cube_texel_size;    // 1 / the atlas's size

// Continuous atlas texel coordinate (texel centres at .5) of cube-frame direction q.
// Face 2a (+) / 2a + 1 (-) has major axis a and face coordinates (q[a+1], q[a+2]) / |q[a]|;
// object blocks hold faces 0 1 2 in their first tile row, 3 4 5 in the second.
vec2 cube_texel(vec3 q, vec2 block) {
    vec3 a = abs(q);
    vec3 uvm;
    float face;
    if (a.x >= a.y && a.x >= a.z) {
        uvm = vec3(q.y, q.z, a.x);
        face = q.x < 0.0 ? 1.0 : 0.0;
    } else if (a.y >= a.z) {
        uvm = vec3(q.z, q.x, a.y);
        face = q.y < 0.0 ? 3.0 : 2.0;
    } else {
        uvm = vec3(q.x, q.y, a.z);
        face = q.z < 0.0 ? 5.0 : 4.0;
    }
    vec2 uv = clamp(uvm.xy / max(uvm.z, 1e-30), -1.0, 1.0);  // q = 0 (at c): any face
    float tile = cube_face_size + 2.0;  // one guard texel each side
    vec2 corner = block + tile * vec2(mod(face, 3.0), floor(face / 3.0));
    return corner + 1.0 + (uv + 1.0) * (0.5 * cube_face_size);
}

// f = |q| - d_layer(q) for the four layers: > 0 beyond that surface, < 0 before it (and
// where the layer has no surface in q's direction).
vec4 cube_f(vec3 q, vec2 block) {
    vec2 uv = cube_texel(q, block) * cube_texel_size;
    return vec4(length(q)) - textureLod(cube_atlas, uv, 0.0);
}

// Do the 2x2 texels that the bilinear lookup of layer `layer` mixes at q hold one
// continuous surface? A silhouette seen from c is a jump between neighbouring texels
// (to another surface or to none), which filtering turns into a steep false surface.
bool cube_continuous(vec3 q, int layer, vec2 block) {
    ivec2 i0 = ivec2(floor(cube_texel(q, block) - 0.5));
    float d00 = texelFetch(cube_atlas, i0, 0)[layer];
    float d10 = texelFetch(cube_atlas, i0 + ivec2(1, 0), 0)[layer];
    float d01 = texelFetch(cube_atlas, i0 + ivec2(0, 1), 0)[layer];
    float d11 = texelFetch(cube_atlas, i0 + ivec2(1, 1), 0)[layer];
    float lo = min(min(d00, d10), min(d01, d11));
    float hi = max(max(d00, d10), max(d01, d11));
    return hi < 0.5 * CUBE_NO_SURFACE && hi - lo <= cube_spread * lo;
}

// Is the sign change of layer `layer` between t = a and b (f(a) = fa) a surface? Bisect
// it until the bracket is below a quarter texel (the width of a face-centre texel at
// the bracket's distance from c), then require a continuous surface under both ends:
// next to a texel without surface, f jumps from about -1e30 to a finite value exactly
// where that texel's weight drops to 0, i.e. on the boundary between two footprints,
// and only the footprint on the near side holds the jump.
bool cube_confirm(vec3 q0, vec3 dq, float a, float b, float fa, int layer, vec2 block) {
    float quarter_texel = 0.5 / cube_face_size;  // of the angle, times the distance from c
    for (int i = 0; i < cube_refine_steps; ++i) {
        if ((b - a) * length(dq) <= quarter_texel * length(q0 + a * dq)) break;
        float m = 0.5 * (a + b);
        float fm = cube_f(q0 + m * dq, block)[layer];
        if ((fm < 0.0) == (fa < 0.0)) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    return cube_continuous(q0 + a * dq, layer, block) && cube_continuous(q0 + b * dq, layer, block);
}

// March layer sign changes of f over [ta, tb] in `steps` steps, the first of them
// shortened by the fraction `jitter`: per-ray offsets turn what a fixed pattern of
// steps would miss everywhere alike (a thin part between two samples) into noise that
// the samples of a pixel average.
bool cube_march(vec3 q0, vec3 dq, float ta, float tb, int steps, float jitter, vec2 block) {
    float dt = (tb - ta) / float(steps);
    float t_prev = ta;
    vec4 f_prev = cube_f(q0 + ta * dq, block);
    for (int i = 0; i <= steps; ++i) {
        float t = i == steps ? tb : ta + (float(i) + jitter) * dt;
        vec4 f = cube_f(q0 + t * dq, block);
        bvec4 crossed = notEqual(lessThan(f_prev, vec4(0.0)), lessThan(f, vec4(0.0)));
        if (any(crossed)) {
            for (int layer = 0; layer < 4; ++layer) {
                if (crossed[layer] && cube_confirm(q0, dq, t_prev, t, f_prev[layer], layer, block)) return true;
            }
        }
        t_prev = t;
        f_prev = f;
    }
    return false;
}

// The march's jitter comes from a stream of its own per pixel (shadow_rays_begin in
// visibility.glsl), one number per query, never from the ray's float bits: their last
// bits can differ between machines (an AMD EPYC and the goldens' machine did), and a hash
// of them would march a grazing ray differently on each.
uint cube_ray_state = 0u;

void cube_rays_begin(uint key) {
    cube_ray_state = key;
}

// A number in [0, 1) for the next query: one PCG step and its output permutation.
float cube_next_jitter() {
    cube_ray_state = cube_ray_state * PCG_MULTIPLIER + PCG_INCREMENT;
    uint h = ((cube_ray_state >> ((cube_ray_state >> 28u) + 4u)) ^ cube_ray_state) * PCG_OUTPUT_MULTIPLIER;
    h = (h >> 22u) ^ h;
    return float(h >> 8) * INV_2_24;
}

// Entry and exit t of the ray q0 + t dq through box [lo, hi] (entry > exit: a miss).
vec2 cube_box_chord(vec3 q0, vec3 inv, vec3 lo, vec3 hi) {
    vec3 t0 = (lo - q0) * inv, t1 = (hi - q0) * inv;
    vec3 tn = min(t0, t1), tf = max(t0, t1);
    return vec2(max(max(tn.x, tn.y), max(tn.z, 0.0)), min(min(tf.x, tf.y), tf.z));
}

bool cube_object_occluded(int k, vec3 origin, vec3 w, float t_max, float jitter) {
    int base = CUBE_RECORD * k;
    vec4 r0 = cube_objects[base];
    vec4 r1 = cube_objects[base + 1];
    vec4 r2 = cube_objects[base + 2], r3 = cube_objects[base + 3];
    vec4 lo = cube_objects[base + 4];
    vec3 hi = cube_objects[base + 5].xyz;
    vec2 block = vec2(r0.w, r1.w);
    vec3 p = origin - r0.xyz;
    vec3 q0 = vec3(dot(r1.xyz, p), dot(r2.xyz, p), dot(r3.xyz, p));
    vec3 dq = vec3(dot(r1.xyz, w), dot(r2.xyz, w), dot(r3.xyz, w));
    // A ray that misses the object's exact box misses the object (a flat one: every ray
    // that leaves it on the side away from c, e.g. every shadow ray from the ground).
    // Otherwise the search covers the chord in the box grown by lo.w, where the impostor
    // lies too (its errors, bilinear and near silhouettes, are far below the margin).
    vec3 safe_dq = mix(dq, mix(vec3(1e-20), vec3(-1e-20), lessThan(dq, vec3(0.0))), lessThan(abs(dq), vec3(1e-20)));
    vec3 inv = 1.0 / safe_dq;
    vec2 tight = cube_box_chord(q0, inv, lo.xyz, hi);
    if (tight.x > min(tight.y, t_max)) return false;
    vec2 chord = cube_box_chord(q0, inv, lo.xyz - lo.w, hi + lo.w);
    float ta = chord.x, tb = min(chord.y, t_max);
    // ... and in the shell r_min <= |q| <= r_max around c that holds every surface.
    float r_min = r2.w, r_max = r3.w;
    float A = max(dot(dq, dq), 1e-30), B = dot(q0, dq), C = dot(q0, q0);
    float outer = B * B - A * (C - r_max * r_max);
    if (outer <= 0.0) return false;
    float s = sqrt(outer);
    ta = max(ta, (-B - s) / A);
    tb = min(tb, (-B + s) / A);
    if (ta >= tb) return false;
    // Inside the inner ball every layer has f < 0: no crossing, so skip it.
    float inner = B * B - A * (C - r_min * r_min);
    float si = sqrt(max(inner, 0.0));
    float ti0 = inner > 0.0 ? max(ta, (-B - si) / A) : tb;
    float ti1 = inner > 0.0 ? min(tb, (-B + si) / A) : tb;
    if (ti1 <= ti0) { ti0 = tb; ti1 = tb; }
    // Steps of at most 2 r_max / cube_steps: a short chord is as finely searched as a
    // long one, in fewer steps.
    float near_length = ti0 - ta, far_length = tb - ti1;
    float step_length = 2.0 * r_max / float(cube_steps);
    int near_steps = near_length > 0.0 ? min(cube_steps, int(ceil(near_length / step_length))) : 0;
    int far_steps = far_length > 0.0 ? min(cube_steps, int(ceil(far_length / step_length))) : 0;
    return (near_steps > 0 && cube_march(q0, dq, ta, ti0, near_steps, jitter, block))
        || (far_steps > 0 && cube_march(q0, dq, ti1, tb, far_steps, jitter, block));
}

bool cube_occluded(vec3 origin, vec3 w, float t_max) {
    float jitter = cube_next_jitter();
    for (int k = 0; k < cube_object_count; ++k) {
        if (cube_object_occluded(k, origin, w, t_max, jitter)) return true;
    }
    return false;
}
