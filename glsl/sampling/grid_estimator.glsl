// estimate() for every grid sampler (numpy twin: fsgl/sampling/grid_estimator.py; the
// paper's section 3): each pixel's R1 x R2 grid in the primary sample space of BSDF
// sampling (materials/bsdf.glsl: the cosine warp on a diffuse surface) holds
// I(u) = L(Lenv(w(u)) * a(u)), a = f·cos/pdf the sample's weight (the albedo where diffuse);
// the sampler's select_cells() chooses cells, and only those get a visibility test.
// GRID_STREAM is the sampler's random stream (fsgl/sampling/registry.py).
#include "grid.glsl"

uniform vec2 grid_shift;  // grid points' offset from their cell centres, in cells (renderer.grid_shift)

Surface grid_surface;   // the pixel being shaded, for grid_take()
vec3 grid_sum;          // sum of weight * a * Lenv * v over the chosen cells

// The direction of a cell's grid point; `weight` its a = f·cos/pdf (0 where pdf = 0).
vec3 grid_direction(int cell, out vec3 weight) {
    int i1 = cell / GRID_R2, i2 = cell - i1 * GRID_R2;
    vec2 u = vec2((float(i1) + 0.5 + grid_shift.x) / float(GRID_R1), (float(i2) + 0.5 + grid_shift.y) / float(GRID_R2));
    vec3 w;
    float pdf;
    weight = bsdf_sample(grid_surface, u, w, pdf);
    if (!(pdf > 0.0)) weight = vec3(0.0);
    return w;
}

void grid_take(int cell, float weight) {
    vec3 a;
    vec3 w = grid_direction(cell, a);
    grid_sum += weight * a * env_radiance(w) * visibility(grid_surface, w);
}

void grid_begin(Surface s) {
    grid_surface = s;
    grid_sum = vec3(0.0);
    for (int cell = 0; cell < GRID_N; ++cell) {
        vec3 a;
        vec3 w = grid_direction(cell, a);
        grid_importance[cell] = luminance(env_radiance(w) * a);
    }
#ifdef FSGL_PLANT_DROP_GRID_ROW
    // Exists only for the regression suite's self-test (tests/test_regression.py): a
    // planted fault that drops grid row FSGL_PLANT_DROP_GRID_ROW (cells i1 = that row).
    for (int i2 = 0; i2 < GRID_R2; ++i2)
        grid_importance[FSGL_PLANT_DROP_GRID_ROW * GRID_R2 + i2] = 0.0;
#endif
}

// F(u) = a * Lenv * v integrates over the primary square to the pixel's radiance, and
// sum weight * F estimates that integral.
vec3 estimate(Surface s, uvec2 pixel) {
    uint rng = pass_rng(pixel, GRID_STREAM);
    grid_begin(s);
    select_cells(rng);
    return grid_sum;
}
