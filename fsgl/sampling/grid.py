"""Grids of importance, the selections samplers make on them, and the estimator.

A grid is an importance array of shape (R1, ..., RD) sampled at cell centres of the unit
cube, flattened row-major (in 2D: flat index i1*R2 + i2, i1 along u1). A sampler returns a
:class:`Selection`: the chosen flat indices (repeats allowed) and per-sample weights w_i
such that ``sum_i w_i F(u_i)`` estimates the grid quadrature ``(1/N) sum_cells F``. Keeping
the weights in the selection (not a formula in the caller) is what lets every sampler --
deterministic, random, with or without repeats -- share one estimator.

All samplers work on float32 (the GPU's precision) with a fixed operation order, so
their GLSL twins reproduce them bit for bit; see docs/sampling.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fsgl.errors import FsglError


@dataclass(frozen=True)
class Selection:
    """The samples one sampler chose on one grid.

    ``cells`` are flat row-major indices in the order the sampler emits them (the order
    the GLSL twin calls ``grid_take``); ``weights`` are float32, one per entry.
    ``total`` is the float32 sum of the importance in row-major order (N*b).
    """

    sampler: str
    grid_shape: tuple[int, ...]
    spp: int
    total: np.float32
    cells: NDArray[np.int64]
    weights: NDArray[np.float32]
    rng_state: int | None = None  # stream state after sampling (random samplers)

    @property
    def count(self) -> int:
        """Number of samples taken (K); may differ from ``spp`` (see docs/sampling.md)."""
        return int(self.cells.size)

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.grid_shape))

    @property
    def threshold(self) -> float:
        """The paper's I_T = N*b/M = total/spp."""
        return float(self.total) / self.spp

    @property
    def mean_importance(self) -> float:
        """The paper's b = total/N, the estimate of the integral of I."""
        return float(self.total) / self.n_cells

    def cell_weights(self) -> NDArray[np.float64]:
        """Dense (N,) weights, repeated draws of one cell summed; 0 where not chosen."""
        dense = np.zeros(self.n_cells)
        np.add.at(dense, self.cells, self.weights.astype(np.float64))
        return dense

    def estimate(self, values: ArrayLike) -> NDArray[np.float64] | float:
        """Sum_i w_i F(u_i) for F given on the whole grid (see :func:`estimate`)."""
        f = _per_cell(np.asarray(values), self.grid_shape)
        out = np.tensordot(self.weights.astype(np.float64), f[self.cells].astype(np.float64), axes=1)
        return float(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class SelectionBatch:
    """Selections on many grids of one shape, stored ragged (CSR) for vectorised use.

    Grid g's samples are ``cells[offsets[g]:offsets[g+1]]``; ``batch[g]`` is its Selection.
    """

    sampler: str
    grid_shape: tuple[int, ...]
    spp: int
    totals: NDArray[np.float32]
    offsets: NDArray[np.int64]
    cells: NDArray[np.int64]
    weights: NDArray[np.float32]
    rng_states: NDArray[np.uint32] | None = None

    def __len__(self) -> int:
        return int(self.totals.size)

    @property
    def counts(self) -> NDArray[np.int64]:
        return np.diff(self.offsets)

    def __getitem__(self, g: int) -> Selection:
        lo, hi = int(self.offsets[g]), int(self.offsets[g + 1])
        rng = None if self.rng_states is None else int(self.rng_states[g])
        return Selection(self.sampler, self.grid_shape, self.spp, self.totals[g],
                         self.cells[lo:hi], self.weights[lo:hi], rng)

    def estimate(self, values: ArrayLike) -> NDArray[np.float64]:
        """Per-grid estimates, shape (B, extra...); ``values`` is (B, *grid_shape, extra...)
        or (B, N, extra...)."""
        f = _per_cell(np.asarray(values), self.grid_shape, lead=1)
        grid_of = np.repeat(np.arange(len(self)), self.counts)
        w = self.weights.astype(np.float64).reshape((-1,) + (1,) * (f.ndim - 2))
        out = np.zeros((len(self),) + f.shape[2:])
        np.add.at(out, grid_of, w * f[grid_of, self.cells])
        return out

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.grid_shape))


def estimate(selection: Selection | SelectionBatch, values: ArrayLike) -> NDArray[np.float64] | float:
    """Estimate of (1/N) sum_cells F from F's values on the grid.

    ``values`` has shape ``grid_shape + extra`` or ``(N,) + extra`` (extra: e.g. RGB);
    for a batch, a leading batch axis. Only the chosen cells are read. An empty selection
    (all-zero grid) estimates exactly 0.
    """
    return selection.estimate(values)


def cell_centres(shape: tuple[int, ...]) -> NDArray[np.float64]:
    """Cell centres of a grid in [0,1)^D: array of shape ``shape + (D,)``, (i + 0.5)/R."""
    axes = [(np.arange(r) + 0.5) / r for r in shape]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def prepare_grids(importances: ArrayLike, grid_ndim: int) -> tuple[NDArray[np.float32], tuple[int, ...]]:
    """(B, N) float32 copy of ``importances`` whose last ``grid_ndim`` axes are the grid.

    Rejects negative and non-finite importance: the samplers' guarantees (weights > 0,
    no NaN) hold only for I >= 0.
    """
    a = np.asarray(importances, dtype=np.float32)
    if grid_ndim < 1 or a.ndim < grid_ndim:
        raise FsglError(f"importance of shape {a.shape} has no {grid_ndim}-d grid")
    shape = tuple(int(r) for r in a.shape[a.ndim - grid_ndim:])
    if min(shape) < 1:
        raise FsglError(f"grid shape {shape} has an empty axis")
    flat = np.ascontiguousarray(a.reshape((-1, int(np.prod(shape)))))
    if not np.all(np.isfinite(flat)) or np.any(flat < 0):
        raise FsglError("importance must be finite and >= 0")
    return flat, shape


def batch_grid_ndim(importances: ArrayLike, grid_ndim: int | None) -> int:
    """Grid dimension of a batch: ``grid_ndim`` or, by default, all axes but the first."""
    return np.ndim(importances) - 1 if grid_ndim is None else grid_ndim


def check_spp(spp: int) -> None:
    if int(spp) != spp or spp < 1:
        raise FsglError(f"spp (M) must be a positive integer, got {spp!r}")


def grid_cdf(grids: NDArray[np.float32]) -> NDArray[np.float32]:
    """(B, N) running float32 sums in row-major order (the order the GLSL loop adds in)."""
    cdf = np.add.accumulate(grids, axis=1, dtype=np.float32)
    if not np.all(np.isfinite(cdf[:, -1])):
        raise FsglError("total importance overflows float32")
    return cdf


def grid_totals(grids: NDArray[np.float32]) -> NDArray[np.float32]:
    """(B,) float32 sums S = N*b, added row-major one cell after the other, as in GLSL."""
    return grid_cdf(grids)[:, -1].copy()


def ragged(chosen: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """(grid index, cell, CSR offsets) of the True entries of a (B, N) mask, cells ascending."""
    grid_of, cells = np.nonzero(chosen)
    offsets = np.concatenate([[0], np.cumsum(chosen.sum(axis=1))]).astype(np.int64)
    return grid_of.astype(np.int64), cells.astype(np.int64), offsets


def _per_cell(values: NDArray, shape: tuple[int, ...], lead: int = 0) -> NDArray:
    """View ``values`` as (lead axes..., N, extra...) whether it came grid-shaped or flat."""
    n = int(np.prod(shape))
    head, body = values.shape[:lead], values.shape[lead:]
    if body[:len(shape)] == shape:
        return values.reshape(head + (n,) + body[len(shape):])
    if body[:1] == (n,):
        return values
    raise FsglError(f"values of shape {values.shape} do not cover a grid of shape {shape}")


def systematic_cells(importance: np.ndarray, order: np.ndarray, running: np.ndarray, count: int,
                     start: np.float32) -> np.ndarray:
    """The cells of ``count`` systematic samples along ``order`` with random start ``start``;
    ``running`` is the float32 running sum of ``importance`` in that order (its last, S).
    GLSL twin: glsl/sampling/systematic.glsl (fs-mis's grid, fs-product's light blocks)."""
    total = running[-1]
    if count == 0 or not total > 0:
        return np.zeros(0, np.int64)
    thresholds = ((np.arange(count, dtype=np.float32) + np.float32(start)) * total).astype(np.float32)
    reached = (running * np.float32(count)).astype(np.float32)
    steps = np.searchsorted(reached, thresholds, side="right")  # first step with C·N_g > (m + U)·S
    last = int(np.flatnonzero(importance[order] > 0)[-1])
    return order[np.minimum(steps, last)]  # a threshold rounded past the end: the last cell
