"""Fourier / cosine spectral method on FFTW (pyfftw); docs/methods.md, spectral.

Nodes are the cell centres of spacing h. Periodic axes are expanded in
exp(i 2 pi m x / L) (real-to-complex rfft), ``free`` axes in cos(pi m x / L)
(DCT-II forward = FFTW REDFT10, DCT-III back = REDFT01), whose every mode already
satisfies n.grad c = n.grad mu = 0 on the domain edge. In that basis the Laplacian
is the diagonal -k^2, so the scheme's resolvent (I - a L + b L^2) is the diagonal
1 + a k^2 + b k^4: changing dt costs one elementwise division. Plans are made once
per run and reused for every transform (``sphch.transforms``). The nonlinear wetting condition has no
such basis, so ``wall`` sides are refused.
"""

from __future__ import annotations

import numpy as np

from sphch.discretization import Discretization, Method, squared
from sphch.grid import centres, five_point_laplacian, node_axes, sample_axes
from sphch.scene import Scene
from sphch.transforms import CellTransform, InverseSymbol, wavenumbers


def symbol(scene: Scene) -> np.ndarray:
    """k^2 = kx^2 + ky^2 in the transform layout of the scene's node grid."""
    kx, ky = wavenumbers(scene.shape(), scene.size, scene.periodic)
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
    tr = CellTransform((ny, nx), scene.periodic, scene["spectral"]["threads"])
    k2 = symbol(scene)
    inverse = InverseSymbol(k2)
    minus_k2 = -k2

    def lap(v):
        return tr.apply(v, minus_k2)

    def solve(a, b, r):
        return tr.apply(r, inverse(a, b))

    def solve_lap(a, b, r):
        return tr.apply(r, inverse.of_laplacian(a, b))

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
        solve_lap=solve_lap,
        gradient_energy=gradient_energy,
        sample=sample,
        lap_bound=float(k2.max()),
        # the Laplacian is dense; its sparse stand-in agrees at long waves and is within (pi/2)^2 at the
        # shortest, which GMRES corrects
        matrices=squared(lambda: five_point_laplacian(scene)),
    )


METHOD = Method(
    name="spectral",
    supports=supports,
    lap_bound=lap_bound,
    discretize=discretize,
    description="Fourier (periodic) / cosine (free) pseudo-spectral, FFTW via pyfftw",
)
