"""Fourier / cosine spectral method on FFTW (pyfftw), DESIGN §2.

Nodes are the cell centres of spacing h. Periodic axes are expanded in
exp(i 2 pi m x / L) (real-to-complex rfft), ``free`` axes in cos(pi m x / L)
(DCT-II forward = FFTW REDFT10, DCT-III back = REDFT01), whose every mode already
satisfies n.grad c = n.grad mu = 0 on the domain edge. In that basis the Laplacian
is the diagonal -k^2, so the scheme's resolvent (I - a L + b L^2) is the diagonal
1 + a k^2 + b k^4: changing dt costs one elementwise division. Plans are made once
per run and reused for every transform. The nonlinear wetting condition has no
such basis, so ``wall`` sides are refused.
"""

from __future__ import annotations

import math

import numpy as np
import pyfftw

from sphch.discretization import Discretization, Method
from sphch.grid import centres, node_axes, sample_axes
from sphch.scene import Scene


def _wavenumbers(n: int, length: float, periodic: bool, rfft_axis: bool) -> np.ndarray:
    if not periodic:
        return np.pi * np.arange(n) / length
    if rfft_axis:
        return 2 * np.pi * np.arange(n // 2 + 1) / length
    return 2 * np.pi * np.fft.fftfreq(n, d=1.0 / n) / length


class _Transforms:
    """Planned forward/backward transforms of a (ny, nx) real array; the layout mixes rfft and DCT."""

    def __init__(self, shape, periodic, threads):
        ny, nx = shape
        px, py = periodic
        flags = ("FFTW_MEASURE",)
        self.real = pyfftw.empty_aligned(shape, dtype="float64")
        self.stages = []  # list of (forward plan, backward plan), applied in order / reverse
        self.scale = 1.0
        if px and py:
            spec = pyfftw.empty_aligned((ny, nx // 2 + 1), dtype="complex128")
            fwd = pyfftw.FFTW(self.real, spec, axes=(0, 1), flags=flags, threads=threads)
            bwd = pyfftw.FFTW(spec, self.real, axes=(0, 1), direction="FFTW_BACKWARD", flags=flags,
                              threads=threads, normalise_idft=False)
            self.stages.append((fwd, bwd))
            self.scale = 1.0 / (nx * ny)
            self.spec = spec
            return
        cos_axes = tuple(a for a, p in ((0, py), (1, px)) if not p)
        mid = pyfftw.empty_aligned(shape, dtype="float64")
        fwd = pyfftw.FFTW(self.real, mid, axes=cos_axes, direction=["FFTW_REDFT10"] * len(cos_axes),
                          flags=flags, threads=threads)
        bwd = pyfftw.FFTW(mid, self.real, axes=cos_axes, direction=["FFTW_REDFT01"] * len(cos_axes),
                          flags=flags, threads=threads)
        self.stages.append((fwd, bwd))
        self.scale = 1.0 / math.prod(2 * shape[a] for a in cos_axes)
        self.spec = mid
        if px or py:
            axis = 1 if px else 0
            n = shape[axis]
            cshape = (ny, nx // 2 + 1) if px else (ny // 2 + 1, nx)
            spec = pyfftw.empty_aligned(cshape, dtype="complex128")
            fwd2 = pyfftw.FFTW(mid, spec, axes=(axis,), flags=flags, threads=threads)
            bwd2 = pyfftw.FFTW(spec, mid, axes=(axis,), direction="FFTW_BACKWARD", flags=flags,
                               threads=threads, normalise_idft=False)
            self.stages.append((fwd2, bwd2))
            self.scale /= n
            self.spec = spec

    def forward(self, v: np.ndarray) -> np.ndarray:
        self.real[:] = v
        for fwd, _ in self.stages:
            fwd.execute()
        return self.spec

    def backward(self) -> np.ndarray:
        """Inverse of the spectrum currently in ``self.spec``, as a new array."""
        for _, bwd in reversed(self.stages):
            bwd.execute()
        return self.real * self.scale


def symbol(scene: Scene) -> np.ndarray:
    """k^2 = kx^2 + ky^2 in the transform layout of the scene's node grid."""
    ny, nx = scene.shape()
    Lx, Ly = scene.size
    px, py = scene.periodic
    kx = _wavenumbers(nx, Lx, px, rfft_axis=px)
    ky = _wavenumbers(ny, Ly, py, rfft_axis=py and not px)
    return ky[:, None] ** 2 + kx[None, :] ** 2


def _interpolation_matrix(n: int, length: float, periodic: bool, targets: np.ndarray) -> np.ndarray:
    """P with P @ f = the spectral interpolant of cell-centred samples f, at ``targets``.

    Periodic: the real trigonometric interpolant (cos/sin up to n/2); otherwise the
    cosine series cos(pi m x / L), m < n, which is the DCT-II interpolant.
    """
    h = length / n
    nodes = centres(length, h)

    def basis(x):
        if not periodic:
            return np.cos(np.pi * np.outer(x, np.arange(n)) / length)
        cols = [np.ones_like(x)]
        for m in range(1, (n + 1) // 2):
            cols += [np.cos(2 * np.pi * m * x / length), np.sin(2 * np.pi * m * x / length)]
        if n % 2 == 0:
            cols.append(np.cos(np.pi * n * (x - nodes[0]) / length))
        return np.column_stack(cols)

    return np.linalg.solve(basis(nodes).T, basis(targets).T).T


def supports(scene: Scene) -> str | None:
    if scene.has_wall:
        return ("spectral: 'wall' sides need the nonlinear wetting condition, which has no "
                "Fourier/cosine basis; use fd, fem or sph")
    return None


def lap_bound(scene: Scene) -> float:
    return float(symbol(scene).max())


def discretize(scene: Scene) -> Discretization:
    if (why := supports(scene)) is not None:
        raise ValueError(why)
    ny, nx = scene.shape()
    h = scene.spacing
    tr = _Transforms((ny, nx), scene.periodic, scene["spectral"]["threads"])
    k2 = symbol(scene)
    k4 = k2 * k2

    def lap(v):
        spec = tr.forward(v.reshape(ny, nx))
        spec *= -k2
        return tr.backward().ravel()

    def solve(a, b, r):
        spec = tr.forward(r.reshape(ny, nx))
        spec /= 1.0 + a * k2 + b * k4
        return tr.backward().ravel()

    W = np.full(nx * ny, h * h)

    def gradient_energy(c):
        return -0.5 * float(W @ (c * lap(c)))

    xs, ys = node_axes(scene)
    sx, sy = sample_axes(scene)
    same = len(sx) == nx and len(sy) == ny
    Px = None if same else _interpolation_matrix(nx, scene.size[0], scene.periodic[0], sx)
    Py = None if same else _interpolation_matrix(ny, scene.size[1], scene.periodic[1], sy)

    def sample(c):
        f = c.reshape(ny, nx)
        return f.copy() if same else Py @ f @ Px.T

    X, Y = np.meshgrid(xs, ys)
    return Discretization(
        method="spectral",
        points=np.column_stack([X.ravel(), Y.ravel()]),
        weights=W,
        wall_measure=np.zeros(nx * ny),
        lap_mu=lap,
        lap_c=lap,
        solve=solve,
        gradient_energy=gradient_energy,
        sample=sample,
        lap_bound=float(k2.max()),
    )


METHOD = Method(
    name="spectral",
    supports=supports,
    lap_bound=lap_bound,
    discretize=discretize,
    description="Fourier (periodic) / cosine (free) pseudo-spectral, FFTW via pyfftw",
)
