"""Finite differences on py-pde's grid, stepped by the shared schemes (docs/methods.md, fd).

Nodes are the cell centres ((i + 1/2) h, (j + 1/2) h) of py-pde's ``CartesianGrid`` of
spacing h = ``domain.spacing``. Both Laplacians are the 5-point stencil

    (L v)_ij = (v_i+1,j + v_i-1,j + v_i,j+1 + v_i,j-1 - 4 v_ij) / h^2

with py-pde's ghost cells: a periodic axis wraps; a ``free`` or ``wall`` side mirrors
the boundary cell (ghost = v_ij, the cell-centred Neumann condition n.grad v = 0).
That is Lmu (n.grad mu = 0 on every non-periodic side) and Lc (the homogeneous part
of c's condition). The matrix is assembled here with scipy.sparse as a Kronecker sum
of the 1D stencils; tests check it against py-pde's own operator on random fields.

Walls: py-pde's ghost-cell form of the wetting condition kappa n.grad c = -f_w'(c),
ghost = c_ij - h f_w'(c_ij) / kappa, adds (ghost - c_ij) / h^2 to L c, so that
-kappa L c gains +f_w'(c_ij) / h per wall face. That is the contract's wall term
g_i = Gamma_i f_w'(c_i) / W_i with W_i = h^2 and Gamma_i = h per wall face of the
cell (2h in a corner between two walls), the wall length in 2D. The discrete energy
sum W f0 + kappa G + sum Gamma f_w then has mu as its W-gradient. Both wall laws use
this surface form; the seed's volume form for its law (eq. 24: the first layer's
W f_w / L0 with L0 = h) is the same except in corner cells (h there instead of 2h).

Resolvent: every axis is periodic or cell-centred Neumann, so L is diagonalised by
the real FFT (periodic axes) and the DCT-II (the others; ``sphch.transforms``) with
eigenvalues -(2 - 2 cos(theta_m)) / h^2 per axis, theta_m = 2 pi m / n (periodic) or
pi m / n (Neumann). (I - a L + b L^2) x = r is therefore one forward transform, a
division by 1 + a lam + b lam^2 (lam the eigenvalue of -L), one inverse: O(n log n),
for any dt, nothing to factorise or cache. On the seed's 100 x 100 periodic grid
``make bench`` measured 0.4-0.5 ms a solve, against 0.55-0.6 s to factorise the same
13-point matrix with scipy's splu (3.6 M non-zeros of fill) and 12-13 ms a solve.
"""

from __future__ import annotations

import numpy as np
import pde
from scipy import sparse

from sphch.discretization import Discretization, Method, squared
from sphch.grid import five_point_laplacian, resample
from sphch.scene import Scene
from sphch.thermo import FreeEnergy, WallLaw
from sphch.transforms import CellTransform, InverseSymbol, wavenumbers

AXIS_SIDES = (("left", "right"), ("bottom", "top"))  # x-, x+ and y-, y+ in py-pde's naming


def pypde_grid(scene: Scene) -> pde.CartesianGrid:
    """py-pde's cell-centred grid of the scene (data layout [ix, iy])."""
    ny, nx = scene.shape()
    Lx, Ly = scene.size
    return pde.CartesianGrid([[0.0, Lx], [0.0, Ly]], [nx, ny], periodic=list(scene.periodic))


def pypde_conditions(scene: Scene, fe: FreeEnergy, wall: WallLaw | None) -> tuple[dict, dict]:
    """py-pde boundary conditions (bc_c, bc_mu) of the scene.

    mu: periodic or n.grad mu = 0. c: periodic; n.grad c = 0 on ``free`` sides; on
    ``wall`` sides the wetting condition n.grad c = -f_w'(c) / kappa as py-pde's
    ``derivative_expression``, where ``value`` is the adjacent cell's c.
    """
    bc_c, bc_mu = {}, {}
    for axis, sides in zip("xy", AXIS_SIDES):
        for sign, side in zip("-+", sides):
            kind = scene.boundary[side]
            key = axis if kind == "periodic" else axis + sign
            bc_mu[key] = "periodic" if kind == "periodic" else {"derivative": 0.0}
            bc_c[key] = bc_mu[key] if kind != "wall" else {"derivative_expression": wetting_expression(wall, fe)}
    return bc_c, bc_mu


def wetting_expression(wall: WallLaw, fe: FreeEnergy) -> str:
    """-f_w'(value) / kappa as a sympy expression in py-pde's ``value``."""
    if wall.law == "cubic":
        return f"{6 * wall.coefficient * wall.cos_alpha / fe.kappa!r} * value * (1 - value)"
    return f"{wall.coefficient * wall.cos_alpha / (2 * fe.kappa)!r} * value**2"


def laplacian(scene: Scene) -> sparse.csr_matrix:
    """The 5-point Laplacian with py-pde's ghost cells (``sphch.grid.five_point_laplacian``)."""
    return five_point_laplacian(scene)


def symbol(scene: Scene) -> np.ndarray:
    """lam = eigenvalue of -L in the layout of ``sphch.transforms``: sum over axes of (2 - 2 cos k h)/h^2."""
    h = scene.spacing
    kx, ky = wavenumbers(scene.shape(), scene.size, scene.periodic)
    return ((2 - 2 * np.cos(ky * h)) / (h * h))[:, None] + ((2 - 2 * np.cos(kx * h)) / (h * h))[None, :]


def wall_measure(scene: Scene) -> np.ndarray:
    """Gamma_i = h per wall face of cell i (row-major over (j, i))."""
    ny, nx = scene.shape()
    G = np.zeros((ny, nx))
    h = scene.spacing
    b = scene.boundary
    for side, index in (("left", (slice(None), 0)), ("right", (slice(None), -1)),
                        ("bottom", (0, slice(None))), ("top", (-1, slice(None)))):
        if b[side] == "wall":
            G[index] += h
    return G.ravel()


def supports(scene: Scene) -> str | None:
    return None  # periodic, free and wall on any side, in any combination


def lap_bound(scene: Scene) -> float:
    return float(symbol(scene).max())


def discretize(scene: Scene) -> Discretization:
    ny, nx = scene.shape()
    h = scene.spacing
    px, py = scene.periodic
    L = laplacian(scene)
    lam = symbol(scene)
    tr = CellTransform((ny, nx), scene.periodic)
    inverse = InverseSymbol(lam)
    stats = {"resolvent": "fft/dct diagonalisation", "laplacian_nnz": int(L.nnz)}

    def lap(v):
        return L @ v

    def solve(a, b, r):
        return tr.apply(r, inverse(a, b))

    def solve_lap(a, b, r):
        return tr.apply(r, inverse.of_laplacian(a, b))

    def gradient_energy(c):
        """1/2 sum over cell faces of (c_i - c_j)^2 (= h^2 |grad c|^2 / 2 per face): -1/2 c.W L c."""
        f = c.reshape(ny, nx)
        total = 0.0
        for axis, p in ((1, px), (0, py)):
            d = np.diff(f, axis=axis, append=f.take([0], axis=axis)) if p else np.diff(f, axis=axis)
            total += float(np.sum(d * d))
        return 0.5 * total

    def sample(c):
        return resample(c.reshape(ny, nx), scene, h).copy()

    cells = pypde_grid(scene).cell_coords  # (nx, ny, 2), py-pde's [ix, iy] layout
    points = cells.transpose(1, 0, 2).reshape(-1, 2)
    return Discretization(
        method="fd",
        points=points,
        weights=np.full(nx * ny, h * h),
        wall_measure=wall_measure(scene),
        lap_mu=lap,
        lap_c=lap,
        solve=solve,
        solve_lap=solve_lap,
        gradient_energy=gradient_energy,
        sample=sample,
        lap_bound=float(lam.max()),
        stats=stats,
        matrices=squared(lambda: L),
        matrices_exact=True,
    )


METHOD = Method(
    name="fd",
    supports=supports,
    lap_bound=lap_bound,
    discretize=discretize,
    description="5-point finite differences on py-pde's CartesianGrid, shared time schemes, "
                "FFT/DCT resolvent",
)
