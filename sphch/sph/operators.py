"""SPH operators as sparse matrices, assembled once (particles do not move; docs/methods.md, sph).

Laplacian, Brookshaw's form (seed eq. 10), with a coefficient alpha:

    (div alpha grad A)_i = sum_j V_j (alpha_i + alpha_j) F_ij (A_i - A_j),
    F_ij = x_ij . grad_i W_ij / r_ij^2 = W'(r_ij) / r_ij  (< 0, pair-symmetric),

so L_ij = -V_j (alpha_i + alpha_j) F_ij off the diagonal and every row sums to zero.
Because V_i V_j F_ij is symmetric, sum_i V_i (L A)_i = 0 for every A: mass
sum_i V_i c_i is conserved to round-off by construction. The fourth derivative is
the nested Laplacian (seed eqs. 11-13, 21-22), L_beta L_alpha.

Convention (docs/model.md, the kappa convention): mu = f0'(c) - kappa L c, the variational
derivative of the seed's eq. (4). The seed's eq. (22) writes kappa lap c as the sum with
(kappa_i + kappa_j) = 2 kappa, which is kappa times the alpha = 1 operator here (whose
alpha_i + alpha_j is the same factor 2), and prints 1/2 in front of it in mu; sphch
follows eq. (4), not that literal 1/2. The engine
uses one constant-coefficient L for both Lmu and Lc (mirrors make both no-flux; the
wall condition enters through the wall term), and applies the biharmonic as L (L v).

Also here: the operator API of the convergence study (``matrices``,
``mode_errors``, ``solved_mode_error``) and Shepard interpolation to a grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from . import boundaries, gmls, kernels, neighbours, particles as particles_mod
from .kernels import Kernel
from .neighbours import Pairs
from .particles import Particles


# sph.laplacian: Brookshaw's (seed eq. 10, conservative) or GMLS of degree 2 or 4 (consistent; ``gmls``)
LAPLACIANS = {"brookshaw": None, "gmls2": 2, "gmls4": 4}


@dataclass(frozen=True)
class Assembly:
    """Particles, their kernel, neighbour pairs, Shepard volumes and the Laplacian L (alpha = 1)."""

    particles: Particles
    kernel: Kernel
    pairs: Pairs
    volume: np.ndarray
    laplacian: sparse.csr_array
    operator: str = "brookshaw"    # which Laplacian (LAPLACIANS)

    @property
    def symmetric(self) -> bool:
        """V L symmetric (mass-conserving, V-self-adjoint): Brookshaw's."""
        return self.operator == "brookshaw"


def brookshaw(pairs: Pairs, volume: np.ndarray, kernel: Kernel, alpha: np.ndarray | None = None
              ) -> sparse.csr_array:
    """The matrix of seed eq. (10); alpha = None is alpha = 1 (the factor alpha_i + alpha_j = 2)."""
    n = pairs.n
    c = kernel.f(pairs.r) * volume[pairs.j]
    c *= 2.0 if alpha is None else (alpha[pairs.i] + alpha[pairs.j])
    diag = np.bincount(pairs.i, weights=c, minlength=n)  # sum_j c_ij: L_ii
    idx = np.arange(n, dtype=pairs.i.dtype)
    return sparse.csr_array((np.concatenate([-c, diag]),
                             (np.concatenate([pairs.i, idx]), np.concatenate([pairs.j, idx]))),
                            shape=(n, n))


def _degree(operator: str):
    if operator not in LAPLACIANS:
        raise ValueError(f"sph.laplacian = {operator!r}: allowed is one of {', '.join(map(repr, LAPLACIANS))}")
    return LAPLACIANS[operator]


def laplacian(operator: str, pairs: Pairs, volume: np.ndarray, kernel: Kernel) -> sparse.csr_array:
    degree = _degree(operator)
    return brookshaw(pairs, volume, kernel) if degree is None else gmls.laplacian(pairs, volume, kernel, degree)


def lattice_stencil(kernel: Kernel, spacing: float, operator: str = "brookshaw") -> tuple[np.ndarray, np.ndarray]:
    """(offsets (m, 2) in units of L0, coefficients L_o) of the Laplacian on the undisturbed lattice,
    the same at every particle (mirrors included: their images are lattice points)."""
    R = int(math.ceil(kernel.support / spacing))
    J, I = np.mgrid[-R:R + 1, -R:R + 1]
    o = np.column_stack([I.ravel(), J.ravel()])
    r = np.hypot(o[:, 0], o[:, 1]) * spacing
    keep = (r > 0) & (r < kernel.support)
    o, r = o[keep], r[keep]
    degree = _degree(operator)
    if degree is None:
        return o, -spacing**2 * 2.0 * kernel.f(r)
    # the volumes are all equal on the lattice, and GMLS weights do not depend on their scale
    return o, gmls.weights(np.zeros(len(r), dtype=np.int64), o * spacing, kernel.w(r), 1, degree, kernel.support)


def assemble_particles(particles: Particles, kernel: Kernel, operator: str = "brookshaw") -> Assembly:
    pairs = neighbours.find(particles, kernel.support, displacements=_degree(operator) is not None)
    volume = particles_mod.shepard_volumes(particles, pairs, kernel)
    return Assembly(particles, kernel, pairs, volume, laplacian(operator, pairs, volume, kernel), operator)


def assemble(scene) -> Assembly:
    """The scene's particles (lattice + disorder) and operators."""
    why = boundaries.check(scene)
    if why:
        raise ValueError(why)
    return assemble_particles(particles_mod.from_scene(scene), kernels.from_scene(scene),
                              scene["sph"]["laplacian"])


def matrices(scene=None, *, particles: Particles | None = None, kernel: Kernel | None = None,
             alpha=None, beta=None) -> tuple[sparse.csr_array, sparse.csr_array]:
    """(Laplacian L_alpha, biharmonic L_beta L_alpha) of seed eqs. (10)-(13), as CSR matrices.

    Give a scene, or particles and a kernel. The biharmonic is formed explicitly here
    (for a study to inspect); the engine itself applies it as two products.
    """
    if scene is not None:
        asm = assemble(scene)
    else:
        asm = assemble_particles(particles, kernel)
    La = asm.laplacian if alpha is None else brookshaw(asm.pairs, asm.volume, asm.kernel, alpha)
    Lb = asm.laplacian if beta is None else brookshaw(asm.pairs, asm.volume, asm.kernel, beta)
    return La, (Lb @ La).tocsr()


def smooth_mode(points: np.ndarray, size, periodic, m: int = 1):
    """(f, lap f, lap^2 f) of f = prod over axes of sin(2 pi m x/L) (periodic) or cos(pi m x/L) (no-flux).

    On a periodic square this is sin(2 pi x/L) sin(2 pi y/L), the study's test function;
    a cosine axis satisfies n.grad f = 0 at the sides, as the mirrors impose.
    """
    f = np.ones(len(points))
    k2 = 0.0
    for axis, (L, p) in enumerate(zip(size, periodic)):
        k = (2 * math.pi if p else math.pi) * m / L
        f = f * (np.sin(k * points[:, axis]) if p else np.cos(k * points[:, axis]))
        k2 += k * k
    return f, -k2 * f, k2 * k2 * f


def mode_errors(asm: Assembly, m: int = 1) -> dict:
    """Max-norm errors of L f and L(L f) against the exact Laplacian and biharmonic, relative to their maxima."""
    p = asm.particles
    f, lap, bih = smooth_mode(p.x, p.size, p.periodic, m)
    Lf = asm.laplacian @ f
    LLf = asm.laplacian @ Lf
    return {"laplacian": float(np.max(np.abs(Lf - lap)) / np.max(np.abs(lap))),
            "biharmonic": float(np.max(np.abs(LLf - bih)) / np.max(np.abs(bih)))}


def solved_mode_error(asm: Assembly, solve, m: int = 1) -> float:
    """Max-norm error of u solving (I + tau L^2) u = (1 + tau k^4) f, tau = 1/k^4 (exact u = f).

    ``solve(a, b, r)`` is a resolvent of (I - a L + b L^2); tau makes both terms equal
    in size, so the error measures the biharmonic inside a solve.
    """
    p = asm.particles
    f, _, bih = smooth_mode(p.x, p.size, p.periodic, m)
    k4 = float(np.max(np.abs(bih)) / np.max(np.abs(f)))
    u = solve(0.0, 1.0 / k4, 2.0 * f)
    return float(np.max(np.abs(u - f)) / np.max(np.abs(f)))


def shepard_matrix(asm: Assembly, targets: np.ndarray, support: float) -> sparse.csr_array:
    """S with (S c)_t = sum_j V_j c_j W(x_t - x_j) / sum_j V_j W(x_t - x_j), a quintic of the given support.

    Mirror images take part, so near a non-periodic side the interpolant is that of
    the even extension.
    """
    k = Kernel("quintic", support)
    pr = neighbours.cross(asm.particles, targets, support)
    w = asm.volume[pr.j] * k.w(pr.r)
    norm = np.bincount(pr.i, weights=w, minlength=len(targets))
    if not np.all(norm > 0):
        bad = int(np.flatnonzero(norm <= 0)[0])
        raise ValueError(f"Shepard interpolation: no particle within {support:g} of the sample point "
                         f"{targets[bad].tolist()}")
    return sparse.csr_array((w / norm[pr.i], (pr.i, pr.j)), shape=(len(targets), asm.particles.n))
