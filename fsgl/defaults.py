"""The defaults that `fsgl render`, `fsgl view`, `fsgl compare` and the Python API share.

One place, so that the three commands and the API render the same image when given the
same scene and no options.
"""

from __future__ import annotations

# Unbiased, and the lowest error at M = 32 on every map in assets/, at `mis`'s time
# (docs/guide/samplers.md, "fs-product"): 0.24-0.84x fs-mis's relative MSE, 0.05-0.18x mis's, where the
# paper's grid samplers are biased under a sun and brdf has fireflies.
DEFAULT_SAMPLER = "fs-product"
DEFAULT_SPP = 32                 # M: visibility-tested samples per pixel, every sampler but reference
DEFAULT_GRID = (16, 64)          # R1 x R2 cells of the grid samplers (the paper's)
DEFAULT_VISIBILITY = "exact"     # the BVH: the truth, and the fastest on llvmpipe (docs/guide/visibility.md)
DEFAULT_SEED = 0
# Sub-pixel positions per pixel (Renderer.render(aa=N), docs/conventions.md 4): edge pixels
# are box-filtered over N positions, 1 shades pixel centres only. aa=4 gives edge pixels
# about 0.32x aa=1's relative MSE at M = 32 on the default scene, interior pixels the same,
# at 1.08x the time (fs-product, 512x384; mis 1.20x; docs/guide/benchmarks.md).
DEFAULT_AA = 4
MAX_AA = 64

# M of `reference` where it renders an image of its own (fsgl render --sampler reference):
# converged enough for the checks of the test suite.
REFERENCE_SPP = 1024
REFERENCE_PASS_SPP = 64          # a progressive sampler renders M in passes of this many samples
# The most samples one lighting pass of a random pixel sampler takes (larger M: equal passes
# of at most this many). llvmpipe (Mesa's gallivm, 22.x) stops any shader loop after 65535
# iterations, counted over its nested loops too, without a word: M = 4096 `brdf` samples of a
# 40-node BVH walk each came out as 2033 (a furnace at half its radiance).
MAX_PASS_SPP = 256
# M of the converged image against which `fsgl compare` measures every sampler's error.
COMPARE_REFERENCE_SPP = 4096

# `fsgl view --drag-scale`: while an orbit or pan drag goes on, frames render at this
# fraction of the render scale (a 16th of the pixels), so that a software renderer keeps
# up with the mouse; full scale again from the button's release.
DEFAULT_DRAG_SCALE = 0.25
