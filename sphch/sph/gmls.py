"""A consistent SPH Laplacian beside Brookshaw's: generalised moving least squares (docs/methods.md, sph).

For particle i with neighbours j (mirror images included) at displacements d_ij and weights
omega_ij = V_j W(r_ij), the operator is

    (L A)_i = sum_j w_ij (A_j - A_i),

with the w_ij of least weighted norm sum_j w_ij^2 / omega_ij that differentiate every
polynomial of degree 1 to m exactly: sum_j w_ij p(d_ij) = (lap p)(0). The differences make
the constants exact too, so L reproduces the Laplacian of every polynomial of degree <= m.
By Lagrange multipliers w_ij = omega_ij P(d_ij) . lambda_i, with G_i lambda_i = b,
G_i = sum_j omega_ij P(d_ij) P(d_ij)^T and b the Laplacians of the monomials P at 0
(Mirzaei, Schaback and Dehghan's GMLS for a derivative functional).

What it buys and costs, in Taylor terms (d ~ h, w ~ 1/h^2): the first monomial it misses has
degree m + 1, so the Laplacian's error is O(h^(m-1)) on disordered particles (O(h^m) on the
lattice for even m, where the odd moments cancel). Nested as L L the error of the inner
product is a rough field, which the outer L amplifies by 1/h^2: O(h^(m-3)) for the biharmonic.
So degree 2 is consistent for the Laplacian and not for the biharmonic; degree 4 is for both.
The w_ij are not pair-symmetric (V_i w_ij != V_j w_ji), so V L has non-zero column sums:
mass is not conserved by the operator itself, and the resolvent is not V-self-adjoint.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from .kernels import Kernel
from .neighbours import Pairs

DEGREES = (2, 4)


def _exponents(m: int) -> list[tuple[int, int]]:
    return [(a, k - a) for k in range(1, m + 1) for a in range(k, -1, -1)]


def weights(i: np.ndarray, d: np.ndarray, omega: np.ndarray, n: int, degree: int, scale: float) -> np.ndarray:
    """The GMLS Laplacian weights w (one per pair) of rows i in 0..n-1, pair displacements d (pairs, 2).

    ``scale`` (the kernel support) makes the monomials of order one, so G is well conditioned.
    """
    if degree not in DEGREES:
        raise ValueError(f"GMLS degree {degree!r}: allowed is one of {DEGREES}")
    ex = _exponents(degree)
    u = d / scale
    P = np.column_stack([u[:, 0] ** a * u[:, 1] ** b for a, b in ex])
    K = P.shape[1]
    G = np.empty((n, K, K))
    for k in range(K):   # a sum per entry of the symmetric G_i: memory of one column, not of pairs x K^2
        wk = omega * P[:, k]
        for m in range(k, K):
            G[:, k, m] = G[:, m, k] = np.bincount(i, weights=wk * P[:, m], minlength=n)
    b = np.array([2.0 / scale**2 if (a, c) in ((2, 0), (0, 2)) else 0.0 for a, c in ex])
    lam = np.linalg.solve(G, np.broadcast_to(b, (n, K))[..., None])[..., 0]
    return omega * np.einsum("pk,pk->p", P, lam[i])


def laplacian(pairs: Pairs, volume: np.ndarray, kernel: Kernel, degree: int) -> sparse.csr_array:
    """L of the module doc as a CSR matrix (rows sum to zero)."""
    n = pairs.n
    w = weights(pairs.i, pairs.d, volume[pairs.j] * kernel.w(pairs.r), n, degree, kernel.support)
    diag = np.bincount(pairs.i, weights=w, minlength=n)
    idx = np.arange(n, dtype=pairs.i.dtype)
    return sparse.csr_array((np.concatenate([w, -diag]),
                             (np.concatenate([pairs.i, idx]), np.concatenate([pairs.j, idx]))), shape=(n, n))
