// Balance heuristic over nb BSDF and ne environment samples (Veach 1997): every sample,
// whichever strategy drew it, contributes f·cos·Lenv·v / (nb * pb + ne * pe). Shared by
// `mis`, `reference` and the glossy pixels of `fs-mis` and `fs-product` (numpy:
// brdf_terms, env_terms in fsgl/sampling/mis.py).

vec3 mis_brdf_term(Surface s, vec2 u, float nb, float ne) {
    vec3 w;
    float pb;
    vec3 weight = bsdf_sample(s, u, w, pb);
    if (pb <= 0.0) return vec3(0.0);
    EnvPoint e = env_at(w);
    return weight * e.radiance * (visibility(s, w) * pb / (nb * pb + ne * e.pdf));
}

vec3 mis_env_term(Surface s, vec2 u, float nb, float ne) {
    EnvPoint e = env_sample(u);
    float pb = bsdf_pdf(s, e.w);
    if (pb <= 0.0 || e.pdf <= 0.0) return vec3(0.0);
    return bsdf_eval(s, e.w) * e.radiance * (visibility(s, e.w) / (nb * pb + ne * e.pdf));
}

// n independent uniform points taken in the order of their `sorted` coordinate (0 or 1):
// that coordinate of point k is (E_0 + ... + E_k) / (E_0 + ... + E_n), E_i = -log(1 - U_i)
// from rng's first n + 1 numbers (exponential spacings: the order statistics of n uniforms),
// the other coordinate the next n numbers as they come. The set of points is that of n
// independent uniform ones, so an estimate summed over them is unchanged in distribution;
// but the k-th point of neighbouring pixels now lies at about the same height, and their
// shadow rays walk the BVH together in the SIMD lanes (numpy twin: fsgl.sampling.mis.sorted_points).
struct SortedPoints {
    uint spacings, others;  // the stream at E_0, at the first other coordinate
    float total;            // E_0 + ... + E_n
    float reached;          // E_0 + ... + E_k after point k
};

// Each E_i is computed twice, for the total here and in order by sorted_points_next,
// rather than kept in an array, which llvmpipe stores and loads lane by lane (a store and
// two loads cost about two sines: tools/bench_local_arrays.py); not timed against it.
SortedPoints sorted_points_begin(uint rng, int n) {
    SortedPoints points = SortedPoints(rng, rng, 0.0, 0.0);
    for (int i = 0; i <= n; ++i) points.total += -log(1.0 - rand01(points.others));
    return points;
}

vec2 sorted_points_next(inout SortedPoints points, int sorted) {
    points.reached += -log(1.0 - rand01(points.spacings));
    float t = min(points.reached / points.total, BELOW_ONE);
    float other = rand01(points.others);
    return sorted == 0 ? vec2(t, other) : vec2(other, t);
}

// `mis`'s estimate: ceil(M/2) BSDF and floor(M/2) environment samples, the BSDF's in the
// order of u.x (the lobe, then the elevation), the environment's in that of u.y (the map's row).
vec3 mis_estimate(Surface s, uvec2 pixel) {
    int nb = (pass_spp + 1) / 2, ne = pass_spp / 2;
    SortedPoints brdf = sorted_points_begin(pass_rng(pixel, STREAM_MIS_BRDF), nb);
    SortedPoints env = sorted_points_begin(pass_rng(pixel, STREAM_MIS_ENV), ne);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < nb; ++k) sum += mis_brdf_term(s, sorted_points_next(brdf, 0), float(nb), float(ne));
    for (int k = 0; k < ne; ++k) sum += mis_env_term(s, sorted_points_next(env, 1), float(nb), float(ne));
    return sum;
}
