"""The contract between a method and the shared time schemes.

Every method reduces the model of docs/model.md to the same semi-discrete system on its
own nodes (grid points, particles, mesh vertices)::

    dc/dt = M Lmu mu,        mu = f0'(c) - kappa Lc c + g(c),
    g_i(c) = Gamma_i f_w'(c_i) / W_i,

where ``Lmu`` is its no-flux (or periodic) Laplacian, ``Lc`` the Laplacian carrying the
homogeneous part of c's boundary condition, ``W`` the nodal volume (quadrature)
weights and ``Gamma`` the wall area belonging to each node (zero off walls). The
discrete free energy whose variational derivative in the W inner product is mu is

    F(c) = sum_i W_i f0(c_i) + kappa G(c) + sum_i Gamma_i f_w(c_i),

with G(c) the method's discrete 1/2 int |grad c|^2 (= -1/2 c.W Lc c where W Lc is
symmetric). Mass is sum_i W_i c_i.

A method hands the schemes a ``Discretization``: the two Laplacians as functions,
and the *resolvent* ``solve(a, b, r)`` that returns x with

    (I - a Lmu + b Lmu Lc) x = r,

which is all a linearly stabilised semi-implicit step needs (a = dt M S,
b = dt M kappa). How it solves (a diagonal in Fourier space, a preconditioned
Krylov method, a cached sparse factorisation) is the method's business; changing
dt must not force the scheme to rebuild anything.

A method whose ``solve`` iterates may also hand over ``precondition(a, b, r)``: a fixed linear
approximation of the same inverse, cheaper than ``solve``. A scheme that only needs the
resolvent as the preconditioner of its own Krylov method (Newton's, ``schemes.newton``) calls
that instead (``approximate_solve``): an outer Krylov method corrects what the approximation
misses, so solving the inner system exactly buys nothing.

A method whose resolvent is exact may also hand over ``solve_lap(a, b, r)``, the same inverse applied to
Lmu r in one pass (a method that diagonalises Lmu and the resolvent by one transform multiplies by
-lam / (1 + a lam + b lam^2) once); Newton's preconditioned Jacobian is made of it
(``resolvent_of_laplacian``, which is ``solve(a, b, lap_mu(r))`` otherwise).

A method may also hand over ``jacobian(a, hM, D, kh)``: v -> a v - hM Lmu (D v - kh Lc v), Newton's
Jacobian, in one pass, and, where it says so, only near that operator (in norm, to a relative tolerance
far below GMRES's; ``jacobian_tol``): the Jacobian serves only as GMRES's operator for Newton's update,
and the exact residual, which decides when Newton stops, corrects what it misses. Newton takes it only
where that tolerance, amplified by a bulk phase's D (``newton._near_enough``), stays below its own.

A method may also hand over ``matrices()``: Lmu and Lmu Lc as sparse matrices (exact, or a sparse
approximation of a method whose operators are not sparse), from which Newton's method assembles
its Jacobian with the variable f'' where the resolvent at one S is too far from it (deep
quenches; docs/schemes.md).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

Vector = np.ndarray


def with_mass(x: Vector, weights: Vector, mass: float) -> Vector:
    """``x`` shifted by a constant so that weights . x = ``mass``.

    An iterative solve (or a transform's round-off) leaves its error in every mode, the constant
    one included; the exact solution's mass is known, so restoring it keeps mass conserved to
    round-off over any number of steps while changing nothing else.
    """
    return x + (mass - float(weights @ x)) / float(weights.sum())


def squared(laplacian: Callable[[], object]) -> Callable[[], tuple]:
    """``matrices`` for a method with one sparse Laplacian L = Lmu = Lc: (L, L L), built on the first
    call from ``laplacian()`` and kept (most runs never ask)."""
    @functools.cache
    def matrices():
        L = laplacian()
        return L, (L @ L).tocsr()
    return matrices


@dataclass(frozen=True)
class Discretization:
    method: str
    points: np.ndarray                      # (n, 2) node coordinates
    weights: np.ndarray                     # (n,) W, volume per node
    wall_measure: np.ndarray                # (n,) Gamma, wall area per node (zeros: no walls)
    lap_mu: Callable[[Vector], Vector]      # Lmu v (no-flux / periodic)
    lap_c: Callable[[Vector], Vector]       # Lc v (homogeneous part of c's condition)
    solve: Callable[[float, float, Vector], Vector]   # x of (I - a Lmu + b Lmu Lc) x = r
    gradient_energy: Callable[[Vector], float]        # G(c) = discrete 1/2 int |grad c|^2
    sample: Callable[[Vector], np.ndarray]            # nodal values -> (ny, nx) on the sample grid
    lap_bound: float                        # an upper bound of the spectral radius of -Lmu and -Lc
    stats: dict = field(default_factory=dict)  # counters a method reports (solver iterations, ...)
    # Lmu as assembled, before any projection the method applies (None: lap_mu projects nothing), so
    # that a conservation check sees a leak the projection would hide
    lap_mu_raw: Callable[[Vector], Vector] | None = None
    # a fixed linear approximation of solve, for a preconditioner (None: solve itself)
    precondition: Callable[[float, float, Vector], Vector] | None = None
    # () -> (Lmu, Lmu Lc) as scipy sparse matrices, or a sparse approximation (None: none offered)
    matrices: Callable[[], tuple] | None = None
    matrices_exact: bool = False            # whether they are Lmu and Lmu Lc themselves, to round-off
    # x of (I - a Lmu + b Lmu Lc) x = Lmu r in one pass, where the method diagonalises both (None: solve(lap_mu))
    solve_lap: Callable[[float, float, Vector], Vector] | None = None
    # (a, hM, D, kh) -> (v -> a v - hM Lmu (D v - kh Lc v)), Newton's Jacobian, where a method applies it
    # in one pass, near the exact one to a stated tolerance (None: composed of lap_c and lap_mu)
    jacobian: Callable[[float, float, Vector, float], Callable[[Vector], Vector]] | None = None
    jacobian_tol: float = 0.0               # ||J~ - J|| / ||J|| of ``jacobian``, the bound the method states

    @property
    def raw_lap_mu(self) -> Callable[[Vector], Vector]:
        return self.lap_mu_raw or self.lap_mu

    @property
    def exact_resolvent(self) -> bool:
        """Whether ``solve`` inverts (I - a Lmu + b Lmu Lc) with this discretization's own Lmu and Lc (to
        round-off, or to its own tolerance): a method that hands over ``precondition`` says it does not."""
        return self.precondition is None

    @property
    def resolvent_of_laplacian(self) -> Callable[[float, float, Vector], Vector]:
        return self.solve_lap or (lambda a, b, r: self.solve(a, b, self.lap_mu(r)))

    def newton_jacobian(self, a: float, hM: float, D: Vector, kh: float, near: bool = False
                        ) -> Callable[[Vector], Vector]:
        """v -> a v - hM Lmu (D v - kh Lc v), Newton's Jacobian: with ``near``, the method's ``jacobian``
        where it has one (near J only), else composed of lap_c and lap_mu."""
        if near and self.jacobian is not None:
            return self.jacobian(a, hM, D, kh)
        return lambda v: a * v - hM * self.lap_mu(D * v - kh * self.lap_c(v))

    @property
    def approximate_solve(self) -> Callable[[float, float, Vector], Vector]:
        return self.precondition or self.solve

    @property
    def n(self) -> int:
        return len(self.weights)


@dataclass(frozen=True)
class Method:
    """A method plugin, registered in the entry point group ``sphch.methods``.

    ``supports(scene)``: None, or the reason this method cannot run the scene (an
    unsupported boundary is a clear error, never a wrong answer).
    ``lap_bound(scene)``: the spectral radius of its -Laplacian at the scene's
    spacing, cheaply, for `sphch info` and the explicit-Euler stability check.
    ``discretize(scene)``: a Discretization, stepped by the shared schemes; or
    ``integrate(scene, times, progress)``: a Trajectory, for a method that keeps its
    own time stepping (``fd-pypde``, py-pde's solver as a py-pde user runs it).
    """

    name: str
    supports: Callable
    lap_bound: Callable
    discretize: Callable | None = None
    integrate: Callable | None = None
    description: str = ""
