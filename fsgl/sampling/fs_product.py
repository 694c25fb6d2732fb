"""`fs-product`: error diffusion over the environment times the cosine, tabulated per normal
(numpy twin of glsl/sampling/fs_product.glsl).

The paper halftones, per pixel, a grid filled with L·cos in the BRDF's primary sample
space. `fs-product` halftones the same product, but on a grid that is the same for every
pixel of a normal: the map's blocks weighted by L times a bound of the cosine for the
pixel's normal bin (fsgl.product_tables, which says how and why). Per pixel and pass:

- Blocks: one-dimensional error diffusion with a random start U along the blocks'
  serpentine, i.e. systematic sampling: sample m takes the block where the bin's CDF
  first passes (m + U)/M. Each block's expected count is exactly M times its probability,
  so the estimate is unbiased, and the M samples are spread over the sphere as evenly as
  the product allows (a sun gets its share of them, give or take one).
- Inside a block: the map's own density (`env`'s), the cell row from the remainder of the
  block's threshold (so stratified too), the cell column from a fresh random number, the
  point in the cell as env places it (SamplingTables.cell_point).
- Density: p(ω) = P_n(block) / P(block) · p_env(ω); each sample contributes
  L·v·(cos θ/π) / p(ω), times the albedo, averaged over the M samples. Since P_n bounds
  the cosine from above, L·cos/p is bounded: no sample can be a firefly.

No visibility or BRDF samples are mixed in: on a diffuse surface the product is the whole
integrand but for visibility. A glossy pixel takes fs-mis's estimate (its grid in BSDF
sampling's primary square) with the tables' light blocks as a third kind of sample
(fsgl.sampling.light_blocks).

Random numbers: stream STREAM_FS_PRODUCT gives U, then one number per sample, in order of m,
for its cell column.
"""

from __future__ import annotations

import math

import numpy as np

from fsgl.envmap import SamplingTables, cdf_remainder, cdf_search, solid_angle_pdf, uv_to_direction
from fsgl.product_tables import ProductTables, normal_bin, serpentine_blocks
from fsgl.sampling.random import STREAM_FS_PRODUCT, rand01_many
from fsgl.sampling import fs_mis
from fsgl.sampling.light_blocks import LightBlocks
from fsgl.sampling.shading import PixelPass

def sample_uv(tables: SamplingTables, product: ProductTables, bin_index: int, start: np.float32,
              column_xi: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The M = len(column_xi) samples of a pixel in normal bin ``bin_index``: map (u, v)
    (M, 2) and the sampler's (u, v) density at them; None if the bin sees no light."""
    cdf = product.block_cdf[bin_index]
    blocks = len(cdf) - 1
    if not cdf[-1] > 0:
        return None
    spp = len(column_xi)
    thresholds = ((np.arange(spp, dtype=np.float32) + np.float32(start)) / np.float32(spp)).astype(np.float32)
    step = cdf_search(cdf, blocks, thresholds)
    remainder = cdf_remainder(thresholds, cdf[step], cdf[step + 1])
    br, bc = product.blocks
    block = serpentine_blocks(br, bc)[step]
    uv, pdf_uv = product.block_points(tables, block, remainder, column_xi)
    ratio = (cdf[step + 1] - cdf[step]) / product.block_probability[block]
    return uv, (pdf_uv * ratio).astype(np.float32)


def estimate(p: PixelPass) -> np.ndarray:
    if p.glossy:  # its tables bound the cosine lobe: fs-mis's estimate, with the light blocks
        return fs_mis.estimate(p, LightBlocks.at(p, p.environment.product))
    environment = p.environment
    draws = rand01_many(p.stream(STREAM_FS_PRODUCT), 1 + p.spp)[0]
    n_local = environment.env.to_local(p.normal[None, :])[0]
    result = sample_uv(environment.tables, environment.product, int(normal_bin(n_local, environment.product.bins)),
                       draws[0], draws[1:])
    if result is None:
        return np.zeros(3)
    uv, pdf_uv = result
    w = environment.env.to_world(uv_to_direction(uv.astype(np.float64)))
    pdf = solid_angle_pdf(pdf_uv, uv[:, 1])
    cos = w @ p.normal
    ok = (cos > 0) & (pdf > 0)
    terms = p.lookup(w[ok]) * (p.visibility(w[ok]) * cos[ok] / math.pi / pdf[ok])[:, None]
    return p.albedo * terms.sum(axis=0) / p.spp
