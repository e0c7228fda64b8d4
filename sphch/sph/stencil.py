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

For Newton's Jacobian a v - hM L (D v - kh L v), which need only be near its exact value, ``truncated``
drops the outermost offsets (their weights nearly zero) to a stated tolerance in norm, keeping L's
null space and conservation, and ``Stencil.jacobian`` forms both products in one pass, in the weights'
precision (docs/methods.md#newtons-jacobian).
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

    def jacobian(self, v: np.ndarray, D: np.ndarray, kh: float, a: float, hM: float) -> np.ndarray:
        """a v - hM L (D v - kh L v), Newton's Jacobian, in one pass: both products over one padded array,
        in the weights' precision (the result in double)."""
        ny, nx = self.shape
        grid = (ny, nx)
        return _jacobian(self.weights, self.shifts, np.ascontiguousarray(v, dtype=float).reshape(grid),
                         np.ascontiguousarray(D, dtype=float).reshape(grid), float(kh), float(a), float(hM),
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


def truncated(stencil: Stencil, tol: float, dtype=np.float64) -> Stencil:
    """The stencil without its outermost offsets, for an operator that need only be near L: pairs of
    offsets (o, -o) are dropped, smallest first, while ||L - L~||_inf <= ``tol`` ||L||_inf, and the
    weights dropped from a row are added to its diagonal (offset 0); the weights are stored as ``dtype``.

    Kept so, L~ has L's null space (its rows sum to zero where L's do), and, the pairs dropped
    symmetrically, V L~ stays symmetric where V L is, with zero column sums: L~ conserves where L does
    (to the rounding of ``dtype``)."""
    W = stencil.weights
    magnitude = np.abs(W).sum(axis=1)                         # (blocks, BLOCK): each row's sum of |W|
    norm = float(magnitude.max())
    index = {int(s): k for k, s in enumerate(stencil.shifts)}
    centre = index.get(0)
    pairs = sorted({tuple(sorted({index[s], index.get(-s, index[s])})) for s in index if s != 0},
                   key=lambda pair: float(np.abs(W[:, list(pair)]).sum()))
    dropped, error = [], np.zeros_like(magnitude)
    for pair in pairs if centre is not None else []:
        trial = error + 2.0 * np.abs(W[:, list(pair)]).sum(axis=1)   # off the diagonal and onto it
        if float(trial.max()) > tol * norm:
            break
        dropped += pair
        error = trial
    keep = np.setdiff1d(np.arange(len(stencil.shifts)), dropped)
    weights = W[:, keep].copy()
    if dropped:
        weights[:, int(np.searchsorted(keep, centre))] += W[:, dropped].sum(axis=1)
    return Stencil(np.ascontiguousarray(weights, dtype=dtype), stencil.shifts[keep].copy(), stencil.shape,
                   stencil.halo, stencil.periodic)


@numba.njit(cache=True)
def _padded(v, R, periodic_x, periodic_y, lead, length, like):
    """v (ny, nx) in a flat array of ``like``'s dtype: ``lead`` zeros, then ny + 2R rows of stride nx + 2R,
    zeros after."""
    ny, nx = v.shape
    S = nx + 2 * R
    x = np.empty(length, like.dtype)
    for r in range(ny):
        base = lead + (r + R) * S + R
        x[base:base + nx] = v[r]
    _fill_halo(x, ny, nx, R, periodic_x, periodic_y, lead)
    return x


@numba.njit(cache=True)
def _fill_halo(x, ny, nx, R, periodic_x, periodic_y, lead):
    """Completes a padded array whose interior holds the field: its halo columns and rows (wrapped on
    periodic axes, zeros on free ones) and the zeros before and after them."""
    S = nx + 2 * R
    x[:lead] = 0.0
    for r in range(ny):
        base = lead + (r + R) * S + R
        for c in range(1, R + 1):
            if periodic_x:
                x[base - c] = x[base + (-c) % nx]
                x[base + nx - 1 + c] = x[base + (nx - 1 + c) % nx]
            else:
                x[base - c] = 0.0
                x[base + nx - 1 + c] = 0.0
    for pr in range(ny + 2 * R):
        if R <= pr < ny + R:
            continue
        row = x[lead + pr * S:lead + (pr + 1) * S]
        if periodic_y:
            source = lead + ((pr - R) % ny + R) * S
            row[:] = x[source:source + S]
        else:
            row[:] = 0.0
    x[lead + (ny + 2 * R) * S:] = 0.0


@numba.njit(cache=True, fastmath=True)
def _multiply_add(acc, w, x):
    # a separate loop over equal-length slices: this is the form LLVM vectorises
    for k in range(acc.size):
        acc[k] += w[k] * x[k]


@numba.njit(cache=True, fastmath=True)
def _multiply_add4(acc, w0, x0, w1, x1, w2, x2, w3, x3):
    # four offsets a pass: a quarter of the accumulator's loads and stores
    for k in range(acc.size):
        acc[k] += (w0[k] * x0[k] + w1[k] * x1[k]) + (w2[k] * x2[k] + w3[k] * x3[k])


@numba.njit(cache=True)
def _accumulate(weights, shifts, x, start, padded_out):
    """padded_out[p] = sum_k weights[p, k] x[start + p + shifts[k]], block by block."""
    blocks, n_offsets, B = weights.shape
    for b in range(blocks):
        acc = padded_out[b * B:(b + 1) * B]
        acc[:] = 0.0
        base = start + b * B
        k = 0
        while k + 4 <= n_offsets:
            s0, s1, s2, s3 = base + shifts[k], base + shifts[k + 1], base + shifts[k + 2], base + shifts[k + 3]
            _multiply_add4(acc, weights[b, k], x[s0:s0 + B], weights[b, k + 1], x[s1:s1 + B],
                           weights[b, k + 2], x[s2:s2 + B], weights[b, k + 3], x[s3:s3 + B])
            k += 4
        for j in range(k, n_offsets):
            s = base + shifts[j]
            _multiply_add(acc, weights[b, j], x[s:s + B])


@numba.njit(cache=True)
def _layout(blocks, B, ny, nx, R):
    """(S, lead, start, length) of the padded layout: row stride, leading zeros (the most negative shift
    from the first output is -(R S + R)), the flat index of the first interior row's padded column 0,
    and the padded array's length."""
    S = nx + 2 * R
    start = R + R * S
    return S, R, start, start + blocks * B + R * S + R


@numba.njit(cache=True)
def _product(weights, shifts, v, R, periodic_x, periodic_y):
    blocks, n_offsets, B = weights.shape
    ny, nx = v.shape
    S, lead, start, length = _layout(blocks, B, ny, nx, R)
    padded_out = np.empty(blocks * B)
    _accumulate(weights, shifts, _padded(v, R, periodic_x, periodic_y, lead, length, v), start, padded_out)
    out = np.empty((ny, nx))
    for r in range(ny):
        out[r] = padded_out[r * S + R:r * S + R + nx]
    return out.reshape(ny * nx)


@numba.njit(cache=True)
def _jacobian(weights, shifts, v, D, kh, a, hM, R, periodic_x, periodic_y):
    """a v - hM L (D v - kh L v) with one padded layout for both products, which run in the weights' dtype."""
    blocks, n_offsets, B = weights.shape
    ny, nx = v.shape
    S, lead, start, length = _layout(blocks, B, ny, nx, R)
    padded_out = np.empty(blocks * B, weights.dtype)
    x = _padded(v, R, periodic_x, periodic_y, lead, length, weights)
    _accumulate(weights, shifts, x, start, padded_out)
    for r in range(ny):                   # x becomes the padded D v - kh L v
        base = lead + (r + R) * S + R
        for c in range(nx):
            x[base + c] = D[r, c] * v[r, c] - kh * padded_out[r * S + R + c]
    _fill_halo(x, ny, nx, R, periodic_x, periodic_y, lead)
    _accumulate(weights, shifts, x, start, padded_out)
    out = np.empty((ny, nx))
    for r in range(ny):
        for c in range(nx):
            out[r, c] = a * v[r, c] - hM * padded_out[r * S + R + c]
    return out.reshape(ny * nx)
