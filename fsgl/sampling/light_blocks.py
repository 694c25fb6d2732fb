"""Light-block samples: `fs-product`'s third kind of sample on a glossy pixel (numpy twin of
glsl/sampling/fs_mis_light_blocks.glsl).

The map's most probable blocks (ProductTables.light_blocks: a sun, lamps, windows) are
weighted per pixel by env's probability of the block times the lobe at the block's light,
W_b = P(b) · L(f·cos(ω_b)), ω_b the power-weighted mean direction of its texels. A glossy
lobe sees a few of them; `env` spreads its samples over all, so a small light in the lobe
gets a sample or none, and the grid's 64 cell centres step over it. Here:

- Count: of the k environment samples, n = ⌊½·k·min(1, φ) + ½⌋ (at most k − 1) are light
  samples, φ = E·ΣW / (S₀/N_c) the share of the pixel's light that the blocks hold: E the
  map's power ∫L dω (ProductTables.power), S₀/N_c the grid's mean importance, whose cells
  estimate ∫ L·f·cos. A pixel that no light block shines on keeps all k for the whole map.
  The count depends on the pixel alone, not on random numbers: the estimate stays unbiased.
- Blocks: systematic sampling along the blocks in their order, with a random start U:
  sample m takes the first block whose running weight times n exceeds (m + U)·ΣW (float32,
  fsgl.sampling.grid.systematic_cells); the point in it by env's density restricted to the block
  (ProductTables.block_points), the cell row from the threshold's remainder, the column
  from a fresh number.
- Density: p_l(ω) = W_b/ΣW · p_env(ω)/P(b) inside a light block b, 0 elsewhere, in the
  balance heuristic beside the grid's and env's (fs_mis.glossy_terms).

Random numbers: stream STREAM_FS_PRODUCT_LIGHTS gives U, then one number per sample in order
of m, for its cell column; nothing is drawn when ΣW = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsgl.envmap import cdf_remainder, direction_to_uv, luminance, solid_angle_pdf, uv_to_direction
from fsgl.product_tables import ProductTables
from fsgl.sampling.grid import systematic_cells
from fsgl.sampling.random import STREAM_FS_PRODUCT_LIGHTS, rand01_many
from fsgl.sampling.shading import PixelPass
from fsgl.shared_constants import BELOW_ONE


@dataclass(frozen=True)
class LightBlocks:
    """One glossy pixel's weights of the light blocks."""

    product: ProductTables
    weights: np.ndarray  # (K,) float32, W_b in the order of product.light_blocks
    running: np.ndarray  # (K,) float32, their running sum in that order (the GLSL's additions)

    @property
    def total(self) -> np.float32:
        """ΣW."""
        return self.running[-1] if len(self.running) else np.float32(0)

    @staticmethod
    def at(p: PixelPass, product: ProductTables) -> "LightBlocks":
        directions = p.environment.env.to_world(product.light_directions.astype(np.float64))
        lobe = luminance(p.bsdf.eval(directions))
        weights = (product.block_probability[product.light_blocks] * lobe).astype(np.float32)
        return LightBlocks(product, weights, np.add.accumulate(weights, dtype=np.float32))

    def samples(self, environment_samples: int, grid_total: np.float32, cells: int) -> int:
        """n of the k environment samples (module docstring), from the grid's unclamped ΣI."""
        if not (grid_total > 0 and self.total > 0):
            return 0
        share = np.float32(self.product.power) * self.total / (np.float32(grid_total) / np.float32(cells))
        half = np.float32(0.5) * np.float32(environment_samples) * np.clip(share, np.float32(0), np.float32(1))
        return min(int(np.floor(half + np.float32(0.5))), environment_samples - 1)

    def sample(self, p: PixelPass, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``count`` light samples: world directions (count, 3) and env's density there."""
        if count == 0 or not self.total > 0:
            return np.zeros((0, 3)), np.zeros(0)
        draws = rand01_many(p.stream(STREAM_FS_PRODUCT_LIGHTS), 1 + count)[0]
        slots = systematic_cells(self.weights, np.arange(len(self.weights)), self.running, count, draws[0])
        thresholds = ((np.arange(count, dtype=np.float32) + np.float32(draws[0])) * self.total).astype(np.float32)
        reached = (self.running * np.float32(count)).astype(np.float32)
        before = np.where(slots > 0, reached[np.maximum(slots - 1, 0)], np.float32(0))
        remainder = cdf_remainder(thresholds, before, reached[slots])
        remainder[~(thresholds < reached[-1])] = np.float32(BELOW_ONE)  # rounded past the end: the last light, at its end
        tables = p.environment.tables
        uv, pdf_uv = self.product.block_points(tables, self.product.light_blocks[slots], remainder, draws[1:])
        w = p.environment.env.to_world(uv_to_direction(uv.astype(np.float64)))
        return w, solid_angle_pdf(pdf_uv, uv[:, 1])

    def density(self, p: PixelPass, w: np.ndarray, pe: np.ndarray) -> np.ndarray:
        """p_l at world directions ``w`` (n, 3), ``pe`` env's density there."""
        if not self.total > 0:
            return np.zeros(len(w))
        uv = direction_to_uv(p.environment.env.to_local(w))
        block = self.product.block_of(p.environment.tables, uv)
        slot = self.product.light_slots[block]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(slot >= 0, self.weights[slot] / self.total * pe / self.product.block_probability[block], 0.0)
