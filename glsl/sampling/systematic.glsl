// Systematic sampling along a sequence of items (numpy twin: systematic_cells in
// fsgl/sampling/grid.py): n samples with one random start U in [0, 1) and the items'
// total weight T; sample m belongs to the first item whose running weight times n
// exceeds (m + U)·T. The caller adds the weights up in its order (`precise`) and, after
// each item, takes samples m .. systematic_next(...) - 1 for it. Used by fs-mis's grid and
// fs-product's light blocks.

// Sample m's threshold (m + U)·T: `precise`, so that numpy reproduces the decision.
float systematic_threshold(int m, float start, float total) {
    precise float threshold = (float(m) + start) * total;
    return threshold;
}

// The first sample from m on that an item whose running weight times n is `reached` does
// not take (n at most): the item takes the samples before it.
int systematic_next(int m, int n, float start, float total, float reached) {
    for (; m < n; ++m) {
        if (!(systematic_threshold(m, start, total) < reached)) break;
    }
    return m;
}
