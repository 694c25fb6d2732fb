"""Error-diffusion kernels and scan schedules, shared by ``fs`` and ``fs-serpentine``.

The paper (section 2) scans the grid along its axes and hands a cell's remaining
importance to its *unvisited* neighbours c + delta, delta in {0,1}^D minus 0 (taken in the
scan's own direction, so a serpentine scan mirrors delta along the row axis), with weights
that sum to 1:

- in 2D exactly the paper's w(0,1) = w(1,0) = 3/8, w(1,1) = 2/8;
- in other dimensions w(delta) proportional to 1/|delta| (Euclidean), which the paper's
  2D weights approximate (1, 1, 1/sqrt 2 normalised = 0.369, 0.369, 0.261).

At the border the paper leaves open where the share of a missing neighbour goes; fsgl
renormalises the weights over the neighbours that exist, so importance is lost only at
the very last cell of the scan, which has no unvisited neighbour. In 2D that makes every
border weight exactly 1 (one neighbour left), which the GLSL twin hard-codes.

A schedule is the list of (cell, neighbour cells, float32 weights) in scan order; it is
built once per grid shape and cached, so the per-grid work is only the float32 updates.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fsgl.errors import FsglError

PAPER_WEIGHTS_2D: dict[tuple[int, ...], float] = {(0, 1): 3 / 8, (1, 0): 3 / 8, (1, 1): 2 / 8}


@dataclass(frozen=True)
class Step:
    """One visited cell: where its remainder goes and with which float32 weights."""

    cell: int
    targets: tuple[int, ...]
    weights: tuple[np.float32, ...]


def base_weight(delta: tuple[int, ...]) -> float:
    """Unnormalised weight of neighbour offset ``delta`` (all entries 0 or 1, not all 0)."""
    if len(delta) == 2:
        return PAPER_WEIGHTS_2D[delta]
    return 1.0 / math.sqrt(sum(delta))  # |delta| for a 0/1 vector


def forward_offsets(ndim: int) -> list[tuple[int, ...]]:
    """All delta in {0,1}^D except 0, in a fixed order."""
    return [d for d in itertools.product((0, 1), repeat=ndim) if any(d)]


def renormalised(deltas: list[tuple[int, ...]]) -> tuple[np.float32, ...]:
    """Weights of the existing neighbours ``deltas``, renormalised to sum to 1."""
    raw = [base_weight(d) for d in deltas]
    total = sum(raw)
    return tuple(np.float32(w / total) for w in raw)


@lru_cache(maxsize=64)
def schedule(shape: tuple[int, ...], serpentine: bool = False) -> tuple[Step, ...]:
    """Scan order and diffusion targets for a grid of ``shape``.

    Row-major (last axis fastest) with every axis walked forward; ``serpentine`` (2D only)
    walks odd rows (i1 odd) backwards and mirrors the kernel with them.
    """
    if serpentine and len(shape) != 2:
        raise FsglError(f"the serpentine scan is defined for 2D grids, not {len(shape)}D")
    strides = [int(np.prod(shape[k + 1:])) for k in range(len(shape))]
    deltas = forward_offsets(len(shape))
    steps: list[Step] = []
    for raw in np.ndindex(*shape):
        index, direction = _visit(raw, shape, serpentine)
        exists = [d for d in deltas
                  if all(0 <= i + dk * s < r for i, dk, s, r in zip(index, d, direction, shape))]
        cell = sum(i * s for i, s in zip(index, strides))
        targets = tuple(cell + sum(dk * s * st for dk, s, st in zip(d, direction, strides))
                        for d in exists)
        steps.append(Step(cell, targets, renormalised(exists) if exists else ()))
    return tuple(steps)


def _visit(raw: tuple[int, ...], shape: tuple[int, ...],
           serpentine: bool) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The cell visited at scan position ``raw`` and the scan direction along each axis."""
    if serpentine and raw[0] % 2 == 1:
        return (raw[0], shape[1] - 1 - raw[1]), (1, -1)
    return raw, (1,) * len(shape)
