"""L v for a sparse operator over lattice-born particles, laid out as a stencil so that it vectorises.

Every particle keeps the lattice cell it started in (``Particles.home``), and with d < 1/2 its
neighbours are the particles of the cells within a fixed set of offsets o around that cell. So a
matrix whose entries join particles of nearby cells (the SPH Laplacian, mirrors folded included) is

    (L v)_i = sum_o W_o[i] v[home_i + o],

with W_o[i] the entry between i and the particle of cell home_i + o (zero where there is no pair):
the same entries as the CSR matrix, summed in another order (equal to round-off).

The field is copied into a padded row-major array (rows of stride S = nx + 2R, R the largest
offset; periodic axes wrapped, free axes padded with zeros, which no weight reaches), so that each
offset is one constant shift of the flat index. The product then runs over blocks of ``BLOCK``
outputs, the accumulator of a block in cache, and for each offset one contiguous multiply-add over
the block: a loop the compiler vectorises, which CSR's gather through column indices is not. The
halo columns inside the block are computed and dropped.

Where disorder adds offsets that few particles use (the stencil's zeros exceed ``MAX_ZERO_FILL`` of
its entries), CSR's product is kept.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np
from scipy import sparse

from .particles import Particles

BLOCK = 1024          # outputs a block: its accumulator (8 KiB) stays in the first-level cache
MAX_ZERO_FILL = 0.5   # largest fraction of the stencil's entries that may be zeros


@dataclass(frozen=True)
class Stencil:
    weights: np.ndarray   # (blocks, offsets, BLOCK): W_o at the padded flat positions of a block
    shifts: np.ndarray    # (offsets,) the flat shift of each offset, o_y S + o_x
    shape: tuple[int, int]  # (ny, nx) of the lattice
    halo: int             # R
    periodic: tuple[bool, bool]

    def __call__(self, v: np.ndarray) -> np.ndarray:
        ny, nx = self.shape
        return _product(self.weights, self.shifts, np.ascontiguousarray(v, dtype=float).reshape(ny, nx),
                        self.halo, self.periodic[0], self.periodic[1])


def offsets(L: sparse.csr_array, particles: Particles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, (o_x, o_y) of each entry, values) of L's entries, o the home cell offset, wrapped on periodic axes."""
    coo = sparse.coo_array(L)
    o = (particles.home[coo.col] - particles.home[coo.row]).astype(np.int64)
    ny, nx = particles.shape
    for axis, n in ((0, nx), (1, ny)):
        if particles.periodic[axis]:
            o[:, axis] = (o[:, axis] + n // 2) % n - n // 2
    return coo.row, o, coo.data


def build(L: sparse.csr_array, particles: Particles) -> Stencil | None:
    """The stencil holding L's entries, or None where its zeros would exceed ``MAX_ZERO_FILL``."""
    ny, nx = particles.shape
    n = ny * nx
    if n != L.shape[0]:
        return None
    rows, o, data = offsets(L, particles)
    span = 2 * max(nx, ny) + 1               # one integer per offset: np.unique is slow on rows
    keys, which = np.unique((o[:, 1] + span // 2) * span + o[:, 0] + span // 2, return_inverse=True)
    unique = np.column_stack([keys % span - span // 2, keys // span - span // 2])
    if len(unique) * n * (1.0 - MAX_ZERO_FILL) > len(data):
        return None
    R = int(np.abs(unique).max()) if len(unique) else 0
    S = nx + 2 * R
    blocks = -(-ny * S // BLOCK)
    # output (r, c) sits at padded column c + R of row r, counted from the first interior row
    position = (rows // nx) * S + rows % nx + R
    size = blocks * BLOCK
    flat = np.bincount(which * size + position, weights=data, minlength=len(unique) * size)
    weights = np.ascontiguousarray(flat.reshape(len(unique), blocks, BLOCK).transpose(1, 0, 2))
    shifts = (unique[:, 1] * S + unique[:, 0]).astype(np.int64)
    return Stencil(weights, shifts, (ny, nx), R, particles.periodic)


def product(L: sparse.csr_array, particles: Particles) -> Callable[[np.ndarray], np.ndarray]:
    """v -> L v: by the stencil where it fits (``build``), by CSR elsewhere."""
    stencil = build(L, particles)
    return stencil if stencil is not None else L.__matmul__


@numba.njit(cache=True)
def _padded(v, R, periodic_x, periodic_y, lead, length):
    """v (ny, nx) in a flat array: ``lead`` zeros, then ny + 2R rows of stride nx + 2R, zeros after."""
    ny, nx = v.shape
    S = nx + 2 * R
    out = np.zeros(length)
    for pr in range(ny + 2 * R):
        r = pr - R
        if r < 0 or r >= ny:
            if not periodic_y:
                continue
            r %= ny
        base = lead + pr * S + R
        out[base:base + nx] = v[r]
        if periodic_x:
            for c in range(1, R + 1):
                out[base - c] = v[r, (-c) % nx]
                out[base + nx - 1 + c] = v[r, (nx - 1 + c) % nx]
    return out


@numba.njit(cache=True, fastmath=True)
def _multiply_add(acc, w, x):
    # a separate loop over equal-length slices: this is the form LLVM vectorises
    for k in range(acc.size):
        acc[k] += w[k] * x[k]


@numba.njit(cache=True)
def _product(weights, shifts, v, R, periodic_x, periodic_y):
    blocks, n_offsets, B = weights.shape
    ny, nx = v.shape
    S = nx + 2 * R
    lead = R                              # the most negative shift from the first output is -(R S + R)
    start = lead + R * S                  # flat index of the first interior row's padded column 0
    x = _padded(v, R, periodic_x, periodic_y, lead, start + blocks * B + R * S + R)
    padded_out = np.empty(blocks * B)
    for b in range(blocks):
        acc = padded_out[b * B:(b + 1) * B]
        acc[:] = 0.0
        base = start + b * B
        for k in range(n_offsets):
            s = base + shifts[k]
            _multiply_add(acc, weights[b, k], x[s:s + B])
    out = np.empty(ny * nx)
    for r in range(ny):
        out[r * nx:(r + 1) * nx] = padded_out[r * S + R:r * S + R + nx]
    return out
