"""Planned FFTW transforms (pyfftw) that diagonalise Laplacians on cell-centred lattices.

On a lattice of cell centres, an operator that is translation invariant along a
periodic axis is diagonalised by exp(i k x), k = 2 pi m / L; one whose boundary
condition is the even reflection about the domain edge (a no-flux condition: a
cell-centred Neumann stencil, SPH mirror particles, a cosine series) is diagonalised
by cos(k x), k = pi m / L, i.e. the DCT-II forward (FFTW REDFT10) and DCT-III back
(REDFT01). ``CellTransform`` composes the two: cosine transforms on the open axes,
then a real-to-complex FFT on the periodic ones (pyfftw offers no R2HC), with plans
made once and reused for every call. ``wavenumbers`` gives k in the same layout, so
a method only supplies its symbol lambda(kx, ky) — exact k^2 (spectral), the 5-point
stencil's (fd), or the SPH lattice sum — and ``apply`` multiplies by any function of it.

On a lattice of *vertices* that includes the boundary nodes (finite elements on a
structured mesh), the even reflection about the boundary node is diagonalised by
cos(pi m j / (n - 1)), the DCT-I (FFTW REDFT00, its own inverse up to 2 (n - 1)):
``CellTransform(..., vertices=True)``. There the mass of a field is the trapezoidal
sum (half weights on boundary nodes), and ``apply`` keeps that one.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numba
import numpy as np
import pyfftw


def wavenumbers(shape, size, periodic) -> tuple[np.ndarray, np.ndarray]:
    """(kx, ky) in the layout of ``CellTransform``: rfft halves the last periodic axis."""
    ny, nx = shape
    Lx, Ly = size
    px, py = periodic
    kx = 2 * np.pi * np.arange(nx // 2 + 1) / Lx if px else np.pi * np.arange(nx) / Lx
    if not py:
        ky = np.pi * np.arange(ny) / Ly
    elif px:
        ky = 2 * np.pi * np.fft.fftfreq(ny, d=Ly / ny)
    else:
        ky = 2 * np.pi * np.arange(ny // 2 + 1) / Ly
    return kx, ky


class CellTransform:
    """Planned transforms of a (ny, nx) field: cosine (REDFT10/01) on open axes, then rfft.

    ``forward`` fills and returns an internal spectrum buffer; ``backward`` inverts
    whatever that buffer holds, normalised, into a new flat array.
    """

    def __init__(self, shape, periodic, threads: int = 1, vertices: bool = False):
        px, py = periodic
        flags = ("FFTW_MEASURE",)
        self.real = pyfftw.empty_aligned(shape, dtype="float64")
        self.stages = []
        self.scale = 1.0
        buf = self.real
        cos_axes = [a for a, p in ((0, py), (1, px)) if not p]
        self.weights = np.ones(shape)
        if cos_axes:
            mid = pyfftw.empty_aligned(shape, dtype="float64")
            fwd, bwd = ("FFTW_REDFT00", "FFTW_REDFT00") if vertices else ("FFTW_REDFT10", "FFTW_REDFT01")
            self.stages.append((
                pyfftw.FFTW(buf, mid, axes=cos_axes, direction=[fwd] * len(cos_axes), flags=flags, threads=threads),
                pyfftw.FFTW(mid, buf, axes=cos_axes, direction=[bwd] * len(cos_axes), flags=flags, threads=threads)))
            self.scale /= math.prod(2 * (shape[a] - vertices) for a in cos_axes)
            buf = mid
            if vertices:
                for a in cos_axes:
                    ends = [slice(None)] * 2
                    ends[a] = [0, -1]
                    self.weights[tuple(ends)] *= 0.5
        self.weights = (self.weights / self.weights.sum()).ravel()
        fft_axes = tuple(a for a, p in ((0, py), (1, px)) if p)
        if fft_axes:
            cshape = list(shape)
            cshape[fft_axes[-1]] = shape[fft_axes[-1]] // 2 + 1
            spec = pyfftw.empty_aligned(tuple(cshape), dtype="complex128")
            self.stages.append((
                pyfftw.FFTW(buf, spec, axes=fft_axes, flags=flags, threads=threads),
                pyfftw.FFTW(spec, buf, axes=fft_axes, direction="FFTW_BACKWARD", flags=flags,
                            threads=threads, normalise_idft=False)))
            self.scale /= math.prod(shape[a] for a in fft_axes)
            buf = spec
        self.spec = buf

    def forward(self, v: np.ndarray) -> np.ndarray:
        self.real[:] = v.reshape(self.real.shape)
        for fwd, _ in self.stages:
            fwd.execute()
        return self.spec

    def backward(self) -> np.ndarray:
        for _, bwd in reversed(self.stages):
            bwd.execute()
        return (self.real * self.scale).ravel()

    def apply(self, v: np.ndarray, multiplier: np.ndarray) -> np.ndarray:
        """The operator with eigenvalues ``multiplier`` applied to v.

        Its k = 0 mode maps the mean of v to multiplier[0, 0] times it exactly; the
        transforms round that by ~1e-16 per call, the same way each time, which over
        10^4 steps is a visible mass drift, so the mean (``weights``) is restored.
        """
        mean = self.weights @ v.ravel()
        _multiply(self.forward(v), multiplier)
        out = self.backward()
        _shift_mean(out, self.weights, multiplier.flat[0].real * mean)
        return out


@numba.njit(cache=True)
def _multiply(spec, multiplier):
    """spec *= multiplier in place, a spectrum by a symbol of its shape (numpy casts a real symbol to
    complex chunk by chunk, which costs as much again as the transform of a small field)."""
    flat, m = spec.reshape(-1), multiplier.reshape(-1)
    for i in range(flat.size):
        flat[i] *= m[i]


@numba.njit(cache=True)
def _shift_mean(out, weights, mean):
    """out shifted in place by a constant to the weighted mean ``mean`` (the weights sum to 1)."""
    shift = mean - weights @ out
    for i in range(out.size):
        out[i] += shift


@numba.njit(cache=True)
def _resolvent_symbol(lam, a, b, lap):
    """1 / (1 + a lam + b lam^2), times -lam where ``lap``, in one pass."""
    out = np.empty_like(lam)
    flat, values = out.reshape(-1), lam.reshape(-1)
    for i in range(values.size):
        x = values[i]
        flat[i] = (-x if lap else 1.0) / (1.0 + a * x + b * x * x)
    return out


class InverseSymbol:
    """(a, b) -> 1 / (1 + a lam + b lam^2): the resolvent (I - a L + b L^2)^-1's eigenvalues for a
    fixed symbol lam = -eig(L). The last ``keep`` are kept: Newton's Krylov iterations and an adaptive
    step's trials ask for the same few (a, b) many times over, and the division costs as much as a
    transform."""

    def __init__(self, lam: np.ndarray, keep: int = 16):
        self.lam, self.keep = lam, keep
        self._kept: OrderedDict = OrderedDict()

    def __call__(self, a: float, b: float) -> np.ndarray:
        return self._get(a, b, False)

    def of_laplacian(self, a: float, b: float) -> np.ndarray:
        """-lam / (1 + a lam + b lam^2): the resolvent applied to L, in one multiplication."""
        return self._get(a, b, True)

    def _get(self, a: float, b: float, lap: bool) -> np.ndarray:
        d = self._kept.get((a, b, lap))
        if d is None:
            d = _resolvent_symbol(self.lam, a, b, lap)
            self._kept[(a, b, lap)] = d
            if len(self._kept) > self.keep:
                self._kept.popitem(last=False)
        return d
