"""The semi-implicit resolvent of the SPH engine: x with (I - a L + b L^2) x = r (docs/methods.md, resolvent).

``cg`` (the default, what ``auto`` means) and ``krylov`` are Krylov methods preconditioned by
the same operator on the undisturbed lattice. On the cell-centred lattice of spacing L0 the
SPH Laplacian (either operator) is translation invariant, so e^{i k.x} is an eigenvector of -L
with the lattice symbol

    lambda(k) = sum_o L_o (1 - cos k.o),

o running over the lattice offsets inside the kernel support and L_o the operator's coefficient
there (Brookshaw's: L_o = -L0^2 2 F(|o|) > 0, so lambda >= 0). Periodic axes are
diagonalised by the FFT (k = 2 pi m / L); on free and wall axes the mirrored lattice
operator is diagonalised exactly by the cosine basis cos(pi m x / L) (DCT-II forward,
FFTW REDFT10, and DCT-III back, REDFT01), because the even extension the mirrors
impose is that cosine itself. The preconditioner is then the diagonal
1 + a lambda + b lambda^2: a new dt costs one division, nothing is refactorised.
On the undisturbed lattice it is the exact inverse (checked once at set-up), and
a solve is one forward and one backward transform, no iteration.

With disorder, ``cg`` runs conjugate gradients in the V inner product <u, v>_V = sum_i V_i u_i v_i.
V L is symmetric (V_i L_ij = -2 V_i V_j F_ij, mirrors included: ``boundaries``) and -V L is
positive semi-definite (a weighted graph Laplacian), so for a, b >= 0 the resolvent is
V-self-adjoint and V-positive definite. The lattice inverse P0 is symmetric in the plain inner
product, so P0 V (applied as P0 (V r) / mean V) is V-self-adjoint, which CG needs. ``krylov`` is
GMRES(60) (scipy) with P0 as it stands, the former default. Both start from the
preconditioned right-hand side and stop at a relative residual of 1e-10. The exact solution
has sum_i V_i x_i = sum_i V_i r_i (L has zero V-weighted column sums), and the Krylov solution
is corrected by the constant that restores it, so that the solver's residual does not leak mass.

``lu``: scipy's sparse LU of the assembled matrix, cached per (a, b): the
reference in tests and a choice for small problems.

A Laplacian whose V L has non-zero column sums (GMLS, ``gmls``) does not conserve mass by
itself. The engine's Lmu then removes the V-weighted mean of L v (``method``): it is the
projected operator L~ = L - 1 c^T with c = V L / sum V, while Lc is L itself. Both resolvents
solve with (I - a L~ + b L~ L), so that a step conserves mass as the rest of the scheme does:
Krylov by applying it, LU by the Sherman-Morrison formula for the rank-one term,
(I - a L~ + b L~ L) = A0 + 1 u^T with A0 = I - a L + b L^2 and u = a c - b L^T c.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as spla

from ..discretization import with_mass
from .kernels import Kernel
from . import stencil
from .operators import lattice_stencil
from ..transforms import CellTransform, InverseSymbol, wavenumbers

RTOL = 1e-10
RESTART = 60
MAX_CYCLES = 20
LU_CACHE = 6        # factorisations kept (the scheme alternates a few step sizes)
KRYLOV_METHODS = ("cg", "gmres")
EXACT = 1e-12  # relative difference below which L is taken to be the lattice operator


def column_leak(L, volume) -> np.ndarray | None:
    """c = V L / sum V, the V-weighted column sums of L (None when they are zero, as Brookshaw's are)."""
    c = (volume @ L) / volume.sum()
    return None if np.abs(c).max() <= EXACT * abs(L).max() else c


def lattice_symbol(kernel: Kernel, spacing: float, kx: np.ndarray, ky: np.ndarray,
                   laplacian: str = "brookshaw") -> np.ndarray:
    """lambda(k) on the grid kx (last axis) x ky (first axis): the eigenvalues of -L on the lattice,
    sum_o L_o (1 - cos k.o) over the operator's lattice stencil (``operators.lattice_stencil``)."""
    offsets, coefficients = lattice_stencil(kernel, spacing, laplacian)
    lam = np.zeros((len(ky), len(kx)))
    for (ox, oy), co in zip(offsets * spacing, coefficients):
        lam += co * (1.0 - np.cos(ky[:, None] * oy + kx[None, :] * ox))
    return lam


class KrylovResolvent:
    """CG in the V inner product (``method="cg"``) or GMRES (``"gmres"``) on (I - a L + b L^2),
    preconditioned by the lattice operator's exact inverse (see module doc)."""

    def __init__(self, L, volume, kernel: Kernel, particles, rtol: float = RTOL, max_cycles: int = MAX_CYCLES,
                 threads: int = 1, method: str = "cg", laplacian: str = "brookshaw", L_times=None):
        if method not in KRYLOV_METHODS:
            raise ValueError(f"Krylov method {method!r}: allowed is one of {', '.join(KRYLOV_METHODS)}")
        self.L = L
        self._L_times = stencil.product(L, particles) if L_times is None else L_times  # v -> L v
        self.V = volume
        self.leak = column_leak(L, volume)
        self.method = method
        self.rtol = rtol
        self.max_cycles = max_cycles
        self._v_scaled = volume / volume.mean()
        shape = particles.shape
        self.transform = CellTransform(shape, particles.periodic, threads)
        kx, ky = wavenumbers(shape, particles.size, particles.periodic)
        self.lam = lattice_symbol(kernel, particles.spacing, kx, ky, laplacian)
        self._inverse_symbol = InverseSymbol(self.lam)
        n = particles.n
        self._shape = (n, n)
        self.exact = self._is_lattice_operator()
        self.stats = {"solver": "cg" if method == "cg" else "krylov", "solves": 0, "iterations": 0,
                      "iterations_max": 0, "preconditioner_exact": self.exact}

    def _is_lattice_operator(self) -> bool:
        """True if L is the lattice operator (undisturbed particles): then the preconditioner is the inverse.

        Checked once on a random vector; L and the symbol are both fixed, so it then
        holds for every (a, b) and no solve needs a residual.
        """
        v = np.random.default_rng(0).standard_normal(self._shape[0])
        Lv = self.L @ v
        return bool(np.linalg.norm(Lv - self.transform.apply(v, -self.lam)) <= EXACT * np.linalg.norm(Lv))

    def precondition(self, a, b, r):
        return self.transform.apply(r, self._inverse_symbol(a, b))

    @property
    def of_laplacian(self):
        """x of (I - a L + b L^2) x = L r in one transform where L is the lattice operator (None elsewhere)."""
        if not self.exact:
            return None

        def solve_lap(a, b, r):
            self.stats["solves"] += 1
            return self.transform.apply(r, self._inverse_symbol.of_laplacian(a, b))
        return solve_lap

    @property
    def approximation(self):
        """The lattice inverse as the Discretization's ``precondition`` (None on the lattice, where
        the solve is that inverse already)."""
        return None if self.exact else self.precondition

    def precondition_v(self, a, b, r):
        """P0 (V r) / mean(V): the lattice inverse made self-adjoint in the V inner product.

        A x = r is V A x = V r with V A symmetric, and V A is V0 A0 on the lattice (V0 = mean V), so
        (V0 A0)^-1 V r is the natural preconditioned residual; V^-1/2 P0 V^1/2, also V-self-adjoint,
        took more iterations (docs/methods.md, resolvent).
        """
        return self.transform.apply(self._v_scaled * r, self._inverse_symbol(a, b))

    def _less_leak(self, Lx, x):
        return Lx if self.leak is None else Lx - self.leak @ x

    def lap_mu(self, x):
        """L~ x (module doc): L x, less its V-weighted mean where L leaks mass."""
        return self._less_leak(self._L_times(x), x)

    def apply(self, a, b, x):
        """(I - a L~ + b L~ L) x, with L x formed once for both terms."""
        Lx = self._L_times(x)
        return x - a * self._less_leak(Lx, x) + b * self.lap_mu(Lx)

    def __call__(self, a: float, b: float, r: np.ndarray) -> np.ndarray:
        self.stats["solves"] += 1
        if self.exact:
            x = self.precondition(a, b, r)
        else:
            # CG needs a V-positive operator: 1 + a lambda + b lambda^2 > 0 for every lambda >= 0
            x, its = self._cg(a, b, r) if self.method == "cg" and a >= 0 and b >= 0 else self._gmres(a, b, r)
            self.stats["iterations"] += its
            self.stats["iterations_max"] = max(self.stats["iterations_max"], its)
        return with_mass(x, self.V, float(self.V @ r))

    def _cg(self, a, b, r):
        """Preconditioned conjugate gradients in the V inner product (Hestenes-Stiefel), from x0 = P r.

        The stopping test is on the V-norm of the recursively updated residual.
        """
        V = self.V
        x = self.precondition_v(a, b, r)
        res = r - self.apply(a, b, x)
        goal = self.rtol * math.sqrt(float(V @ (r * r)))
        limit = RESTART * self.max_cycles  # GMRES's budget of iterations
        its = 0
        z = self.precondition_v(a, b, res)
        p = z
        rho = float(V @ (res * z))
        while math.sqrt(float(V @ (res * res))) > goal:
            if its == limit:
                self._fail("CG", its, a, b, r, x)
            q = self.apply(a, b, p)
            curvature = float(V @ (p * q))
            if not curvature > 0:
                self._fail("CG", its, a, b, r, x)
            alpha = rho / curvature
            x = x + alpha * p
            res = res - alpha * q
            its += 1
            z = self.precondition_v(a, b, res)
            rho, rho_old = float(V @ (res * z)), rho
            p = z + (rho / rho_old) * p
        return x, its

    def _gmres(self, a, b, r):
        A = spla.LinearOperator(self._shape, matvec=lambda v: self.apply(a, b, v), dtype=float)
        M = spla.LinearOperator(self._shape, matvec=lambda v: self.precondition(a, b, v), dtype=float)
        count = [0]

        def inner(_):
            count[0] += 1

        x, info = spla.gmres(A, r, x0=self.precondition(a, b, r), rtol=self.rtol, atol=0.0, restart=RESTART,
                             maxiter=self.max_cycles, M=M, callback=inner, callback_type="pr_norm")
        if info != 0:
            self._fail("GMRES", count[0], a, b, r, x)
        return x, count[0]

    def _fail(self, name, its, a, b, r, x):
        res = float(np.linalg.norm(r - self.apply(a, b, x)))
        raise RuntimeError(
            f"sph: {name} did not reach the relative residual {self.rtol:g} in {its} iterations "
            f"(a = dt M S = {a:.4g}, b = dt M kappa = {b:.4g}; reached {res / np.linalg.norm(r):.3g}); "
            f"the particle disorder may be too large for the lattice preconditioner: use sph.solver = 'lu'")


class LUResolvent:
    """Sparse LU of (I - a L + b L^2), factorised once per (a, b) and kept for the last few pairs
    (with L~ for a leaking L: the module doc)."""

    def __init__(self, L, volume):
        self.L = sparse.csc_array(L)
        self.V = volume
        self.leak = column_leak(self.L, volume)
        self._LL = None
        self._lu: OrderedDict = OrderedDict()
        self.stats = {"solver": "lu", "solves": 0, "factorisations": 0}

    def factor(self, a, b):
        key = (a, b)
        lu = self._lu.get(key)
        if lu is None:
            if self._LL is None:
                self._LL = (self.L @ self.L).tocsc()
            n = self.L.shape[0]
            A = (sparse.identity(n, format="csc") - a * self.L + b * self._LL).tocsc()
            # A's pattern is symmetric (L's and L^2's): minimum degree on A^T + A orders it with less
            # fill than the default COLAMD, and factorises 100^2 particles at +-5 % in a third of its time
            lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
            if self.leak is not None:
                c = self.leak
                u = a * c - b * (self.L.T @ c)
                z = lu.solve(np.ones(n))
                lu = (lu, z, u, 1.0 + u @ z)
            self.stats["factorisations"] += 1
            self._lu[key] = lu
            if len(self._lu) > LU_CACHE:
                self._lu.popitem(last=False)
        else:
            self._lu.move_to_end(key)
        return lu

    def __call__(self, a: float, b: float, r: np.ndarray) -> np.ndarray:
        self.stats["solves"] += 1
        lu = self.factor(a, b)
        if self.leak is None:
            return lu.solve(r)
        lu, z, u, denominator = lu
        y = lu.solve(r)
        return y - z * ((u @ y) / denominator)
