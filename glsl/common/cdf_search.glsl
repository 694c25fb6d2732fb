// Searches of a sampling table's CDF; CDF(i) is a function that reads entry i (a texel
// fetch). The numpy twin of both: fsgl.envmap.cdf_search; the guides: fsgl/cdf_guide.py.

// Largest i in [0, n) with CDF(offset + i) <= xi, for a cdf of n+1 entries from 0 to 1.
#define ENV_SEARCH(CDF, OFFSET, N, XI, RESULT) {                        \
    int lo_ = 0, hi_ = (N);                                             \
    while (hi_ - lo_ > 1) {                                             \
        int mid_ = (lo_ + hi_) >> 1;                                    \
        if (CDF((OFFSET) + mid_) <= (XI)) lo_ = mid_; else hi_ = mid_;  \
    }                                                                   \
    RESULT = lo_; }

// ENV_SEARCH for XI = x(T), x monotone in a uniform T, over the steps that the search's
// guide (fsgl/cdf_guide.py: its answers at T = k / CELLS, entries GUIDE(GUIDE_OFFSET + k))
// brackets: the same answer in a few fetches instead of log2(steps).
#define ENV_GUIDED_SEARCH(CDF, OFFSET, GUIDE, GUIDE_OFFSET, CELLS, T, XI, RESULT) {  \
    int k_ = min(int((T) * float(CELLS)), (CELLS) - 1);                            \
    int first_ = int(GUIDE((GUIDE_OFFSET) + k_));                                  \
    int steps_ = int(GUIDE((GUIDE_OFFSET) + k_ + 1)) + 1 - first_, found_;         \
    ENV_SEARCH(CDF, (OFFSET) + first_, steps_, XI, found_)                         \
    RESULT = first_ + found_; }
