// Exact ray queries against the BVH that fsgl/visibility/bvh.py builds; the buffer layout
// is documented in that module's docstring. Include once per stage (the loader does).
//
//   bool  bvh_occluded(origin, dir, tmax)           any hit with 0 < t < tmax
//   float bvh_closest_hit(origin, dir, tmax)        nearest t in (0, tmax), or -1.0
//   float bvh_closest_hit(origin, dir, tmax, out int triangle)   and its original index
//
// The ray is origin + t * dir; dir need not be unit length (t is measured in units of
// |dir|), tmax may be huge (1e30 = to infinity), and a zero dir hits nothing. No offset
// is applied: the caller moves shadow-ray origins off the surface.

#include "../common/random.glsl"
#include "../common/atlas.glsl"

// Keep these two in sync with fsgl/visibility/bvh.py (tests/test_bvh.py checks them).
// The texture units are fsgl/gl/bindings.py's (defined in every program).
#define BVH_STACK_SIZE 32
#define BVH_LEAF_COUNT_BITS 3
#define BVH_LEAF_COUNT_MASK ((1 << BVH_LEAF_COUNT_BITS) - 1)

const int BVH_DONE = 0x7fffffff;  // "node" after the last pop: the traversal is over

// Benchmarks (tools/bench_bvh.py) define BVH_COUNT_VISITS: the last traversal's interior
// nodes visited and triangles tested are then left in these two.
#ifdef BVH_COUNT_VISITS
int bvh_visited_nodes, bvh_tested_triangles;
#define BVH_COUNT(counter) ++counter
#else
#define BVH_COUNT(counter)
#endif

// Both arrays are buffer textures, an item's texels one after another: llvmpipe gathers a texel for
// all SIMD lanes at once, where it would fetch a storage buffer lane by lane (1.3-1.8x the
// rays per second), and a buffer texture's texel without a 2D texture's per-lane strides.
layout(binding = UNIT_BVH_NODES) uniform usamplerBuffer bvh_nodes;         // 2 texels a node
layout(binding = UNIT_BVH_TRIANGLES) uniform samplerBuffer bvh_triangles;  // 3 texels a triangle
uniform vec3 bvh_grid_origin, bvh_grid_step;  // of the nodes' 16-bit box planes

// Child k (0 or 1) of interior node `node`: the grid coordinates of its box's planes,
// rounded outward, and its reference. One texel a child, half the fetches of float boxes
// (1.1x the rays a second).
void bvh_child(int node, int k, out vec3 q_lo, out vec3 q_hi, out int ref) {
    uvec4 t = texelFetch(bvh_nodes, 2 * node + k);
    q_lo = vec3(uvec3(t.x, t.x >> 16, t.y) & 0xffffu);
    q_hi = vec3(uvec3(t.y >> 16, t.z, t.z >> 16) & 0xffffu);
    ref = int(t.w);
}

// Word k (0, 1, 2) of stored triangle j: (v0, id), (e1, 0), (e2, 0).
vec4 bvh_triangle_word(int j, int k) {
    return texelFetch(bvh_triangles, 3 * j + k);
}

// |dir| components below this are replaced by it (with their sign): 1/dir stays finite
// and (grid_origin - origin) * inv_dir is never 0 * inf = NaN.
const float BVH_MIN_DIR = 1e-20;

// A ray's distances to the grid's planes, t = a + q b per axis with a = (grid_origin -
// origin) / dir and b = grid_step / dir: one multiply-add a plane, where the plane itself
// and then its distance took three operations (1.06x the lighting pass with rays, Duck).
// Each t is rounded at most 7 times, so it is within 7 ulps of (|a| + |q b|), less than
// BVH_SLAB_SLACK (|a| + 65535 |b|), of the exact plane's distance: a_lo and a_hi move a
// by that much outward (a lower plane's t toward the ray's start, an upper one's away,
// whichever comes first along the ray), and the box's distances contain the exact
// planes'. Those planes lie a grid step outside the child's true box
// (fsgl/visibility/bvh.py), so no ray misses a box that it touches (pbrt-v4 makes the
// same guarantee, "Robust ray-bounds intersection", with a widened far end).
const float BVH_SLAB_SLACK = 1e-6;
const float BVH_GRID_MAX = 65535.0;  // the largest 16-bit grid coordinate

struct BvhSlabs {
    vec3 a_lo, a_hi, b;
};

// 1 / dir, each component at least BVH_MIN_DIR in magnitude first.
vec3 bvh_inverse_direction(vec3 dir) {
    vec3 safe_dir = mix(dir, mix(vec3(BVH_MIN_DIR), vec3(-BVH_MIN_DIR), lessThan(dir, vec3(0.0))),
                        lessThan(abs(dir), vec3(BVH_MIN_DIR)));
    return 1.0 / safe_dir;
}

BvhSlabs bvh_slabs(vec3 origin, vec3 inv_dir) {
    vec3 a = (bvh_grid_origin - origin) * inv_dir;
    vec3 b = bvh_grid_step * inv_dir;
    vec3 slack = (abs(a) + BVH_GRID_MAX * abs(b)) * BVH_SLAB_SLACK * sign(inv_dir);
    return BvhSlabs(a - slack, a + slack, b);
}

// Entry distance of the ray into the box of grid planes [q_lo, q_hi] if it overlaps
// [0, tmax], else -1.
float bvh_box_entry(vec3 q_lo, vec3 q_hi, BvhSlabs r, float tmax) {
    vec3 t0 = r.a_lo + q_lo * r.b;
    vec3 t1 = r.a_hi + q_hi * r.b;
    vec3 tn = min(t0, t1), tf = max(t0, t1);
    float t_near = max(max(tn.x, tn.y), max(tn.z, 0.0));
    float t_far = min(min(tf.x, tf.y), min(tf.z, tmax));
    return t_near <= t_far ? t_near : -1.0;
}

// Möller–Trumbore against stored triangle j (v0, e1, e2): t, or -1 for a miss, the hit's
// barycentric weights of v1 and v2 in `uv`, and its coverage word (fsgl/visibility/bvh.py). Branch-free because llvmpipe runs 8
// rays in SIMD lanes anyway. Degenerate triangles have zero edges, so det == 0 and they
// are rejected explicitly (not through NaN comparisons).
float bvh_triangle_t(int j, vec3 origin, vec3 dir, out vec2 uv, out float coverage) {
    vec3 v0 = bvh_triangle_word(j, 0).xyz;
    vec4 word1 = bvh_triangle_word(j, 1);
    vec3 e1 = word1.xyz;
    coverage = word1.w;
    vec3 e2 = bvh_triangle_word(j, 2).xyz;
    vec3 p = cross(dir, e2);
    float det = dot(e1, p);
    float inv_det = 1.0 / det;
    vec3 s = origin - v0;
    vec3 q = cross(s, e1);
    float u = dot(s, p) * inv_det;
    float v = dot(dir, q) * inv_det;
    bool inside = det != 0.0 && u >= 0.0 && v >= 0.0 && u + v <= 1.0;
    uv = vec2(u, v);
    return inside ? dot(e2, q) * inv_det : -1.0;
}

// Cut-out surfaces (fsgl/visibility/bvh_alpha.py, which documents the tables): a hit on a
// triangle with a coverage record counts where its surface covers the hit point ("mask":
// coverage >= cutoff; "blend": with probability = coverage, the ray's own random number).
#if defined(BVH_ALPHA) && BVH_ALPHA
#include "cut_out.glsl"

uint bvh_alpha_state = 0u;  // this ray's stream: bvh_rays_begin(), then one step per query
uint bvh_alpha_query = 0u;

void bvh_rays_begin(uint key) {
    bvh_alpha_state = key;
}

// The coverage at barycentric weights uv of cut-out triangle record `record`.
bool bvh_covers(int record, vec2 uv) {
    CutOut c = cut_out_at(record, uv);
    if (c.mask) return c.coverage >= c.cutoff;
    uint state = bvh_alpha_query ^ uint(record) * GOLDEN_RATIO_32;
    return rand01(state) < c.coverage;
}

// Whether a hit at barycentric weights uv on a triangle of coverage word `coverage` (1 +
// its record, 0 opaque) stops the ray.
bool bvh_blocks(float coverage, vec2 uv) {
    return coverage == 0.0 || bvh_covers(int(coverage) - 1, uv);
}
#else
void bvh_rays_begin(uint key) {}
#endif

// The traversal's stack of postponed siblings: the top BVH_STACK_REGISTERS entries in
// variables (r0 the top), the deeper ones in an array. llvmpipe stores to and loads from a
// dynamically indexed array lane by lane; the variables shift with one select per entry
// for all lanes, and the array is touched only where a lane holds more than
// BVH_STACK_REGISTERS entries (rare: a ray postpones few siblings at a time). llvmpipe
// still runs those two accesses at every step, masked (it runs the body of a loop that no
// lane enters once: docs/guide/benchmarks.md), but no longer every entry's. 0.90-0.95x the
// lighting pass's time with 4 variables, against the array alone; 2 and 8 were slower
// than 4; a short stack with a restart trail and no array at all, no faster.
const int BVH_STACK_REGISTERS = 4;  // the shader's own: Python does not need it
struct BvhStack {
    int size;            // entries, registers and array together
    int r0, r1, r2, r3;  // entries size-1, size-2, size-3, size-4 (where they exist)
};
int bvh_stack_deep[BVH_STACK_SIZE - BVH_STACK_REGISTERS];  // entry i < size - 4 at index i

// Push `ref` where `push` holds (branch-free: every lane runs it, masked by `push`).
void bvh_stack_push(inout BvhStack s, bool push, int ref) {
    bool spill = push && s.size >= BVH_STACK_REGISTERS;
    while (spill) {  // masked: a lane that does not spill keeps the array as it was
        bvh_stack_deep[s.size - BVH_STACK_REGISTERS] = s.r3;
        break;
    }
    if (push) {
        s.r3 = s.r2;
        s.r2 = s.r1;
        s.r1 = s.r0;
        s.r0 = ref;
        s.size += 1;
    }
}

// The top entry, removed, where `pop` holds; BVH_DONE for an empty stack.
int bvh_stack_pop(inout BvhStack s, bool pop) {
    int top = s.size > 0 ? s.r0 : BVH_DONE;
    pop = pop && s.size > 0;
    if (pop) {
        s.r0 = s.r1;
        s.r1 = s.r2;
        s.r2 = s.r3;
    }
    bool refill = pop && s.size > BVH_STACK_REGISTERS;
    while (refill) {  // masked, likewise
        s.r3 = bvh_stack_deep[s.size - BVH_STACK_REGISTERS - 1];
        break;
    }
    s.size -= pop ? 1 : 0;
    return top;
}

// The one traversal behind both queries. Callers pass a constant any_hit, so after
// inlining the compiler drops the branches of the other mode. Returns the stored index
// of the hit triangle (or -1); t_hit is its distance (tmax when nothing was hit).
//
// Written for llvmpipe, which runs 8 rays in SIMD lanes and executes both sides of every
// if for all lanes (masked); only loops are left early, once no lane remains in them.
// Hence (Aila & Laine 2009, "while-while") an inner loop walks interior nodes until the
// ray reaches a leaf, and only then are triangles tested, so the lanes enter the leaf
// loop together instead of each paying for the others' leaves at every node; and the
// stack's top lives in variables (BvhStack).
int bvh_trace(vec3 origin, vec3 dir, float tmax, bool any_hit, out float t_hit) {
    BvhSlabs slabs = bvh_slabs(origin, bvh_inverse_direction(dir));
    float best = tmax;
    int hit = -1;
    // Postponed siblings: at an interior node of depth d at most d wait here, and the
    // builder keeps d <= BVH_STACK_SIZE - 1, so a spill's index, size - 4 <= d - 4, is in
    // bounds.
    BvhStack stack = BvhStack(0, BVH_DONE, BVH_DONE, BVH_DONE, BVH_DONE);
    int node = 0;  // interior: 0 <= node < BVH_DONE; a leaf: node < 0
#if defined(BVH_ALPHA) && BVH_ALPHA
    bvh_alpha_query = pcg_next(bvh_alpha_state);  // a "blend" surface's decisions, for this query
#endif
#ifdef BVH_COUNT_VISITS
    bvh_visited_nodes = 0;
    bvh_tested_triangles = 0;
#endif
    while (true) {
        while (uint(node) < uint(BVH_DONE)) {
            BVH_COUNT(bvh_visited_nodes);
            vec3 lo0, hi0, lo1, hi1;  // grid coordinates
            int ref0, ref1;
            bvh_child(node, 0, lo0, hi0, ref0);
            bvh_child(node, 1, lo1, hi1, ref1);
            float near0 = bvh_box_entry(lo0, hi0, slabs, best);
            float near1 = bvh_box_entry(lo1, hi1, slabs, best);
            // Nearer child first (for closest hits it shrinks best sooner), the other later.
            bool both = near0 >= 0.0 && near1 >= 0.0;
            bool swap = near1 < near0;
            bvh_stack_push(stack, both, swap ? ref0 : ref1);
            bool neither = near0 < 0.0 && near1 < 0.0;
            int next = both ? (swap ? ref1 : ref0) : (near0 >= 0.0 ? ref0 : ref1);
            int popped = bvh_stack_pop(stack, neither);
            node = neither ? popped : next;
        }
        if (node == BVH_DONE) break;
        int code = ~node;
        int first = code >> BVH_LEAF_COUNT_BITS;
        int end = first + (code & BVH_LEAF_COUNT_MASK) + 1;
        // Opaque triangles first; a cut-out one that the ray meets is only noted here.
        bool cut_out_met = false;
        for (int j = first; j < end; ++j) {
            BVH_COUNT(bvh_tested_triangles);
            vec2 uv;
            float coverage;
            float t = bvh_triangle_t(j, origin, dir, uv, coverage);
#if defined(BVH_ALPHA) && BVH_ALPHA
            bool met = t > 0.0 && t < best;
            cut_out_met = cut_out_met || (met && coverage != 0.0);
            if (met && coverage == 0.0) {
#else
            if (t > 0.0 && t < best) {
#endif
                best = t;
                hit = j;
                if (any_hit) break;
            }
        }
#if defined(BVH_ALPHA) && BVH_ALPHA
        // Then the leaf's cut-out triangles, where a ray met one: a loop that no SIMD lane
        // enters costs one masked pass of its body a leaf (llvmpipe runs a loop's body at
        // least once), where testing coverage inside the loop above paid for it at every
        // triangle (the default scene with a cut-out box 1.3x).
        while (cut_out_met && !(any_hit && hit >= 0)) {
            for (int j = first; j < end; ++j) {
                vec2 uv;
                float coverage;
                float t = bvh_triangle_t(j, origin, dir, uv, coverage);
                if (t > 0.0 && t < best && coverage != 0.0 && bvh_blocks(coverage, uv)) {
                    best = t;
                    hit = j;
                    if (any_hit) break;
                }
            }
            break;
        }
#endif
        if (any_hit && hit >= 0) break;
        node = bvh_stack_pop(stack, true);
    }
    t_hit = best;
    return hit;
}

bool bvh_occluded(vec3 origin, vec3 dir, float tmax) {
    float t;
    return bvh_trace(origin, dir, tmax, true, t) >= 0;
}

float bvh_closest_hit(vec3 origin, vec3 dir, float tmax, out int triangle) {
    float t;
    int j = bvh_trace(origin, dir, tmax, false, t);
    triangle = j >= 0 ? floatBitsToInt(bvh_triangle_word(j, 0).w) : -1;
    return j >= 0 ? t : -1.0;
}

float bvh_closest_hit(vec3 origin, vec3 dir, float tmax) {
    int triangle;
    return bvh_closest_hit(origin, dir, tmax, triangle);
}
