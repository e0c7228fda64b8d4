"""The SPH method of the seed paper as a ``Discretization`` (docs/methods.md, sph; entry point ``sph``).

Particles on the cell-centred lattice with seeded disorder and Shepard volumes
(``particles``, seed eq. 9), neighbours once by cKDTree (``neighbours``), the
Brookshaw Laplacian as one sparse matrix L (``operators``, seed eq. 10; the fourth
derivative as L L, eqs. 11-13), mirror particles at free and wall sides and the
wall term in the first particle layer (``boundaries``, eq. 24), and the
semi-implicit resolvent by lattice-preconditioned CG (in the particle-volume inner
product), GMRES or sparse LU
(``resolvent``). The scheme's Lmu and Lc are both L.

Fields reach the sample grid by Shepard interpolation with a quintic of support
(1 + 2d) L0 (d = ``sph.disorder``): on the undisturbed lattice only the coincident
particle lies inside it (W(L0) = 0), so sampling is the identity there; with
disorder, the support still holds at least the particle of each lattice cell
(displaced by at most sqrt(2) d L0) and smooths over about one spacing, well
inside the interface width. Smoothing with the simulation kernel instead (support
3.1 L0) moves Omega of the seed's periodic run at t = 600 by -0.3 % (contour) and
+0.9 % (Canny) even on the lattice, where this sampling is exact.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import linalg as spla

from . import boundaries, kernels, stencil
from ..discretization import Discretization, Method, squared
from ..grid import five_point_laplacian, sample_axes
from .operators import Assembly, assemble, shepard_matrix
from .resolvent import KrylovResolvent, LUResolvent, lattice_symbol
from ..transforms import wavenumbers

BOUND_MARGIN = 1.01  # on the ARPACK estimate of the largest eigenvalue of -L with disorder
# ||L - L~||_inf / ||L||_inf of the truncated stencil in Newton's Jacobian (its weights in single
# precision, 6e-8): far below GMRES's relative tolerances (1e-4 at the least), so Newton takes the
# updates it takes with L itself
JACOBIAN_TOL = 1e-5


def supports(scene) -> str | None:
    return boundaries.check(scene)


def _lattice_bound(scene) -> float:
    shape = scene.shape()
    kx, ky = wavenumbers(shape, scene.size, scene.periodic)
    return float(lattice_symbol(kernels.from_scene(scene), scene.spacing, kx, ky, scene["sph"]["laplacian"]).max())


def _computed_bound(asm: Assembly) -> float:
    """Spectral radius of -L by ARPACK, with a margin: Brookshaw's -L is similar to the symmetric
    -V^1/2 L V^-1/2; GMLS's is not symmetric (its eigenvalues are near the real axis, measured)."""
    if not asm.symmetric:
        mu = spla.eigs(asm.laplacian, k=1, which="LM", tol=1e-6, return_eigenvectors=False)[0]
        return float(abs(mu)) * BOUND_MARGIN
    s = np.sqrt(asm.volume)
    S = spla.LinearOperator(asm.laplacian.shape, dtype=float,
                            matvec=lambda v: -s * (asm.laplacian @ (v / s)))
    lam = spla.eigsh(S, k=1, which="LA", tol=1e-6, return_eigenvectors=False)[0]
    return float(lam) * BOUND_MARGIN


def lap_bound(scene) -> float:
    """Spectral radius of -L: the lattice symbol's maximum, or computed when the particles are disordered."""
    if scene["sph"]["disorder"] == 0:
        return _lattice_bound(scene)
    return _computed_bound(assemble(scene))


SOLVERS = {"auto": "cg", "cg": "cg", "krylov": "gmres", "lu": "lu"}  # sph.solver -> resolvent


def make_resolvent(asm: Assembly, solver: str, L_times=None):
    """The resolvent ``sph.solver`` names; ``L_times`` (v -> L v, ``stencil.product``) is its product with L."""
    if solver not in SOLVERS:
        raise ValueError(f"sph.solver = {solver!r}: allowed is one of {', '.join(map(repr, SOLVERS))}")
    method = SOLVERS[solver]
    if not asm.symmetric:
        if solver == "cg":
            raise ValueError(f"sph.solver = 'cg' needs a V-self-adjoint Laplacian, and sph.laplacian = "
                             f"{asm.operator!r} is not: allowed with it are 'auto', 'krylov' and 'lu'")
        method = "gmres" if method == "cg" else method
    if method == "lu":
        return LUResolvent(asm.laplacian, asm.volume)
    return KrylovResolvent(asm.laplacian, asm.volume, asm.kernel, asm.particles, method=method,
                           laplacian=asm.operator, L_times=L_times)


def discretize(scene) -> Discretization:
    if (why := supports(scene)) is not None:
        raise ValueError(why)
    asm = assemble(scene)
    L, V = asm.laplacian, asm.volume
    V_sum = float(V.sum())
    p = asm.particles
    d = scene["sph"]["disorder"]
    L_times = stencil.product(L, p)
    solve = make_resolvent(asm, scene["sph"]["solver"], L_times)
    sx, sy = sample_axes(scene)
    X, Y = np.meshgrid(sx, sy)
    S = shepard_matrix(asm, np.column_stack([X.ravel(), Y.ravel()]), (1.0 + 2.0 * d) * p.spacing)

    def lap(v):
        # sum_i V_i (L v)_i = 0 holds exactly only in exact arithmetic: the rounding of
        # L's entries, multiplied by a field that changes slowly (the stabilised scheme's
        # explicit part has mean S c0 ~ 4), drifted the seed's periodic run by 3e-10 by
        # t = 30000; removing the V-weighted mean of L v (zero in exact arithmetic;
        # pairwise np.sum, which rounds less than a BLAS dot) leaves 2e-12. For a GMLS L the
        # mean is not zero: it is L's leak, and removing it is what conserves mass
        y = L_times(v)
        y -= np.sum(V * y) / V_sum
        return y

    # Lc needs no projection (a constant in mu does not move c), and GMLS's would cost it its
    # consistency: the mean removed is the Shepard volumes' quadrature error of the Laplacian
    lap_c = lap if asm.symmetric else L_times

    def gradient_energy(c):
        return -0.5 * float((V * c) @ L_times(c))

    jacobian, jacobian_tol = None, 0.0
    if isinstance(L_times, stencil.Stencil):
        # Newton's Jacobian in one pass, over a stencil without the outermost offsets (nearly zero where
        # disorder brings pairs to the support's edge), in single precision (docs/methods.md#newtons-jacobian).
        # Its V-weighted column sums are zero where L's are, to single-precision rounding, which the
        # Newton update's own mass restoration removes, so only a GMLS L, which leaks, is projected as
        # Lmu is
        near = stencil.truncated(L_times, JACOBIAN_TOL, np.float32)
        jacobian_tol = JACOBIAN_TOL + len(near.shifts) * float(np.finfo(np.float32).eps)  # and the rounding

        def jacobian(a, hM, D, kh):
            if asm.symmetric:
                return lambda v: near.jacobian(v, D, kh, a, hM)

            def projected(v):
                y = near.jacobian(v, D, kh, 0.0, -1.0)
                y -= np.sum(V * y) / V_sum
                return a * v - hM * y
            return projected

    def sample(c):
        return (S @ c).reshape(X.shape)

    bound = _lattice_bound(scene) if d == 0 else _computed_bound(asm)
    solve.stats.update(particles=p.n, nnz=int(L.nnz))
    return Discretization(
        method="sph",
        points=p.x,
        weights=V,
        wall_measure=boundaries.wall_measure(p, V, scene.boundary),
        lap_mu=lap,
        lap_c=lap_c,
        solve=solve,
        gradient_energy=gradient_energy,
        sample=sample,
        lap_bound=bound,
        stats=solve.stats,
        lap_mu_raw=lambda v: L @ v,
        precondition=getattr(solve, "approximation", None),
        solve_lap=getattr(solve, "of_laplacian", None),
        jacobian=jacobian,
        jacobian_tol=jacobian_tol,
        # the particles are the lattice's cells in its order (displaced, under disorder): its 5-point
        # stencil stands in for L, whose ~30 neighbours a row cost ten times as much to factorise
        matrices=squared(lambda: five_point_laplacian(scene)),
    )


METHOD = Method(
    name="sph",
    supports=supports,
    lap_bound=lap_bound,
    discretize=discretize,
    description="SPH (seed paper): Brookshaw Laplacian, nested biharmonic, mirror particles, "
                "lattice-preconditioned CG",
)
