"""`fs-product`: error diffusion over the environment times the cosine, tabulated per normal
(numpy twin of glsl/sampling/fs_product.glsl).

The paper halftones, per pixel, a grid filled with L·cos in the BRDF's primary sample
space. `fs-product` halftones the same product, but on a grid that is the same for every
pixel of a normal: the map's blocks weighted by L times the cosine for the pixel's normal
bin (fsgl.product_tables, which says how and why). Per pixel and pass:

- Blocks: one-dimensional error diffusion with a random start U along the blocks'
  serpentine, i.e. systematic sampling: sample m takes the block where the bin's CDF
  first passes (m + U)/M. Each block's expected count is exactly M times its probability,
  so the estimate is unbiased, and the M samples are spread over the sphere as evenly as
  the product allows (a sun gets its share of them, give or take one).
- Inside a block: the map's own density (`env`'s), the cell row from the remainder of the
  block's threshold (so stratified too), the cell column from a fresh random number, the
  point in the cell as env places it (SamplingTables.cell_point).
- Density: p(ω) = P_n(block) / P(block) · p_env(ω); each sample contributes
  L·v·(cos θ/π) / p(ω), times the albedo, averaged over the M samples. Since P_n holds
  a share of a bound of the cosine, L·cos/p is bounded: no sample can be a firefly.

No visibility or BRDF samples are mixed in: on a diffuse surface the product is the whole
integrand but for visibility. A glossy pixel whose lobe is narrow or strong takes fs-mis's
estimate (its grid in BSDF sampling's primary square) with the tables' light blocks as a
third kind of sample (fsgl.sampling.light_blocks). One whose lobe is broad and weak
(``takes_product``: GGX alpha >= PRODUCT_GLOSSY_MIN_ALPHA and specular share 1 - p_d times
Smith's G1(cos_o)^2 <= PRODUCT_GLOSSY_MAX_PEAK alpha^2 cos_o^2: the lobe's peak f·cos, about
F G1(cos_o)^2 / (4 pi alpha^2 cos_o) at the mirror direction, over the Lambertian's c_d
cos_o / pi, bounded) keeps the
product's samples, each weighted by the whole f·cos / p: still unbiased (p > 0 wherever
cos > 0 and L > 0), and less noisy there than fs-mis, whose grid lies in BSDF sampling's
square and whose other samples ignore the lobe. Rough plastics (glTF's default roughness
is 1) and rough metals: relative MSE 1.1-5.8x lower under the interior, night and clear-sky
maps; the thresholds are where spheres of metal and plastic of roughness 0.15-1 under those
maps, and the glossy scene's grazing ground under all four, stopped gaining
(tools/bench_broad_lobes.py, docs/guide/samplers.md).

Random numbers: stream STREAM_FS_PRODUCT gives U, then one number per sample, in order of m,
for its cell column.
"""

from __future__ import annotations

import math

import numpy as np

from fsgl.envmap import SamplingTables, cdf_remainder, cdf_search, solid_angle_pdf, uv_to_direction
from fsgl.materials.bsdf import Bsdf
from fsgl.materials.ggx import smith_g1
from fsgl.product_tables import ProductTables, normal_bin, serpentine_blocks
from fsgl.sampling.random import STREAM_FS_PRODUCT, rand01_many
from fsgl.sampling import fs_mis
from fsgl.sampling.light_blocks import LightBlocks
from fsgl.sampling.shading import PixelPass
from fsgl.shared_constants import PRODUCT_GLOSSY_MAX_PEAK, PRODUCT_GLOSSY_MIN_ALPHA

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


def takes_product(bsdf: Bsdf) -> bool:
    """Whether a point's lobe is broad and weak enough for the product's samples (diffuse:
    always; glsl/sampling/fs_product.glsl product_suits)."""
    if not bsdf.has_specular:
        return True
    alpha = np.float32(bsdf.params.alpha)
    masking = float(smith_g1(np.array([bsdf.cos_o]), float(alpha))[0])
    return bool(alpha >= np.float32(PRODUCT_GLOSSY_MIN_ALPHA)
                and (1.0 - bsdf.diffuse_probability) * masking ** 2
                <= PRODUCT_GLOSSY_MAX_PEAK * alpha * alpha * bsdf.cos_o ** 2)


def estimate(p: PixelPass) -> np.ndarray:
    if not takes_product(p.bsdf):  # a narrow lobe: fs-mis's estimate, with the light blocks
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
    if p.glossy:  # the whole f·cos: the albedo is not a factor
        terms = p.lookup(w[ok]) * p.bsdf.eval(w[ok]) * (p.visibility(w[ok]) / pdf[ok])[:, None]
        return terms.sum(axis=0) / p.spp
    terms = p.lookup(w[ok]) * (p.visibility(w[ok]) * cos[ok] / math.pi / pdf[ok])[:, None]
    return p.albedo * terms.sum(axis=0) / p.spp
