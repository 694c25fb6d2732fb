"""The error-diffusion scan behind ``fs`` and ``fs-serpentine`` (numpy twin of
glsl/sampling/diffusion.glsl).

Both samplers are one scan with two knobs:

- ``fs``: row-major scan in D dimensions; a sample where the accumulated importance is
  *greater than* I_T (the paper: "if the scalar importance is greater than the
  threshold"; the importance compared is the grid point's current, accumulated one), then
  I_T is subtracted; the remainder goes to the unvisited neighbours (kernel.py).
- ``fs-serpentine`` (the authors' GPU variant, 2D): serpentine scan, a sample where the
  accumulator exceeds I_T/2, subtract I_T (classic error diffusion: remainders may go
  negative, which centres the quantisation error and makes the count robustly M).

Choices that the paper leaves open, shared with the GLSL twin:

- Units: the scan runs on M*I with threshold S = sum(I) (= M*I_T). The decision path then
  uses only +, -, * and comparisons, which GLSL 4.x requires to be correctly rounded;
  computing I_T = S/M would need a division, which GLSL allows to be 2.5 ulp off and would
  break bit-exact agreement with numpy.
- A cell whose original importance is 0 is never chosen (its weight F/I would be
  infinite); its accumulated remainder passes on.
- Weights use the actual count K: w_i = S / (K * N * I(u_i)) with I the *original*
  importance. This is the paper's b/M * F/I when K = M, and it keeps F proportional to I
  exact (the estimate is b * mean of F/I) when the scan ends with K != M, which happens:
  see docs/sampling.md.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fsgl.sampling.grid import (SelectionBatch, batch_grid_ndim, check_spp, grid_totals, prepare_grids,
                                ragged)
from fsgl.sampling.kernel import schedule


def diffusion_scan(grids: NDArray[np.float32], totals: NDArray[np.float32], shape: tuple[int, ...],
                   spp: int, *, serpentine: bool, level: float) -> NDArray[np.bool_]:
    """The (B, N) mask of cells an error-diffusion scan chooses on each of B grids.

    ``level`` is the take-level as a fraction of I_T (1 for fs, 1/2 for serpentine; both
    exact in float32); ``totals`` are :func:`grid_totals` of ``grids``. The batch is
    vectorised; the per-grid float32 operations and their order are those of
    ``grid_error_diffusion`` in glsl/sampling/diffusion.glsl.
    """
    take_at = totals * np.float32(level)
    # (N, B): a cell's accumulators for all grids are contiguous.
    acc = (np.float32(spp) * grids).T.copy()
    allowed = (grids > 0).T
    chosen = np.zeros_like(allowed)
    # The fullest cell seen, for a scan that would otherwise end with no sample at all.
    best_value = np.full(grids.shape[0], -np.inf, np.float32)
    best_cell = np.zeros(grids.shape[0], np.int64)
    for step in schedule(shape, serpentine):
        rem = acc[step.cell]
        fuller = allowed[step.cell] & (rem > best_value)
        best_value = np.where(fuller, rem, best_value)
        best_cell = np.where(fuller, step.cell, best_cell)
        take = allowed[step.cell] & (rem > take_at)
        rem = np.where(take, rem - totals, rem)
        chosen[step.cell] = take
        for target, weight in zip(step.targets, step.weights):
            acc[target] += rem * weight  # product rounded, then the sum: no FMA
    # With M = 1 the accumulator can at best reach I_T, never exceed it: the paper's rule
    # takes nothing and the pixel would be black. Take the fullest cell instead, so the
    # estimate stays exact (F ∝ I) for any M; with M >= 2 this never triggers on grids
    # whose importance does not all sit in the last cells.
    empty = ~chosen.any(axis=0) & (totals > 0)
    chosen[best_cell[empty], np.flatnonzero(empty)] = True
    return chosen.T


def diffusion_batch(name: str, importances: ArrayLike, spp: int, grid_ndim: int | None,
                     serpentine: bool, level: float) -> SelectionBatch:
    check_spp(spp)
    grids, shape = prepare_grids(importances, batch_grid_ndim(importances, grid_ndim))
    totals = grid_totals(grids)
    chosen = diffusion_scan(grids, totals, shape, spp, serpentine=serpentine, level=level)
    grid_of, cells, offsets = ragged(chosen)
    count = np.diff(offsets)[grid_of]
    weights = totals[grid_of] / ((count * grids.shape[1]).astype(np.float32) * grids[grid_of, cells])
    return SelectionBatch(name, shape, spp, totals, offsets, cells, weights.astype(np.float32))
