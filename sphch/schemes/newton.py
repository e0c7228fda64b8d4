"""Newton-Krylov for the nonlinear system of one convex-splitting step, on the contract alone.

A step asks for c with

    R(c) = alpha c - base - h M Lmu [mu_I(c) + E] = 0,   mu_I(c) = f_c'(c) - kappa_h Lc c,

(E the explicit part of mu, kappa_h = kappa plus the Douglas-Dupont term), whose
Jacobian is J v = alpha v - h M Lmu (D v - kappa_h Lc v) with D = f_c''(c) >= 0. J is
the resolvent's operator with a *variable* S = D; the method's resolvent at the
constant S = max D (rounded up on the ladder 2^(k/4)),

    P^-1 r = solve(h M S / alpha, h M kappa_h / alpha, r / alpha),

is exact where D is largest (the bulk phases, the stiffest part) and preconditions
GMRES (scipy) for the rest (docs/schemes.md says how it was chosen and where it is weak).

Each Newton update is damped so that c stays inside (0, 1) for the log potential:
no node moves more than 90 % of its distance to 0 or 1 in one iteration, so every
iterate, and so the accepted solution, is admissible by construction. An update's
weighted mean is removed (R has none), so mass is exactly that of the initial guess.
The iteration stops when the error left, estimated from the largest update and the
contraction of the updates, is below ``fraction`` of the step's change max|c - origin|
(origin = c^n), or of ``floor`` when the change is smaller (the error estimate's own floor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import linalg as spla

from ..discretization import with_mass
from .control import ladder_up
from .model import implicit_inverse
from .splitting import Splitting

FRACTION_TO_BOUNDARY = 0.9
KRYLOV_RTOL = 1e-2     # looser (1e-1) let the seed's sharp box drive Newton iterates onto c = 1 in floating point
KRYLOV_RESTART = 40
KRYLOV_CYCLES = 5
MAX_NEWTON = 12
CAP_FACTOR = 1.0  # S is capped at CAP_FACTOR kappa lap_bound


class NewtonFailure(RuntimeError):
    """The step's nonlinear system was not solved; the step is retried smaller."""


@dataclass
class System:
    split: Splitting
    alpha: float
    base: np.ndarray
    explicit: np.ndarray      # E, the explicit part of mu (a vector)
    h: float
    kappa_h: float
    theta: float = 0.0        # share of the explicit force at the new level: theta J_E (c - star)
    star: np.ndarray | None = None

    def residual(self, c):
        disc, M = self.split.model.disc, self.split.model.fe.M
        mu = self.split.dfc(c) - self.kappa_h * disc.lap_c(c) + self.explicit
        if self.theta:
            mu = mu + self.theta * self.split.explicit_jacobian(c - self.star)
        return self.alpha * c - self.base - self.h * M * disc.lap_mu(mu)


def _preconditioner(D, s_cap):
    """The resolvent's S and the diagonal scaling Lambda of the Newton preconditioner.

    The Jacobian's D = f_c'' spans decades on a deep quench (kT / c in the bulk phases). A
    resolvent at one S is exact only where D = S. Scaling the update by Lambda = max(D, S)/S
    turns D into min(D, S) where D > S (the bulk, where D dominates the operator), so one
    resolvent at a capped S serves both the bulk and the interfaces. The cap is
    ``CAP_FACTOR`` kappa lap_bound: above it the gradient term no longer competes with D at any
    resolved wavenumber. Below the cap (shallow quenches) it is the resolvent at S = max D.
    """
    S = ladder_up(float(np.max(D)))
    if S <= s_cap:
        return S, None
    return s_cap, np.maximum(D, s_cap) / s_cap


def _damping(c, delta, singular: bool) -> float:
    if not singular:
        return 1.0
    damp = 1.0
    down, up = delta < 0, delta > 0
    if np.any(down):
        damp = min(damp, float(np.min(FRACTION_TO_BOUNDARY * c[down] / -delta[down])))
    if np.any(up):
        damp = min(damp, float(np.min(FRACTION_TO_BOUNDARY * (1.0 - c[up]) / delta[up])))
    return damp


def solve(system: System, guess: np.ndarray, origin: np.ndarray, fraction: float, floor: float, counts,
          contraction: float = 1.0) -> tuple[np.ndarray, float]:
    """Damped Newton-GMRES from ``guess`` (admissible, of the right mass) to an error below ``stop``.

    The error left after an update of size s is about rho s / (1 - rho), rho the contraction of the
    updates (Hairer & Wanner's test): measured from the second iteration on, and at the first taken
    from the previous step's solve (``contraction``; 1 = unknown, so at least two iterations).
    Returns the solution and the last contraction measured.
    """
    split = system.split
    disc, M = split.model.disc, split.model.fe.M
    W = disc.weights
    a, h, kh = system.alpha, system.h, system.kappa_h
    n = disc.n
    c = guess.copy()
    R = system.residual(c)
    rho, previous = contraction, None
    s_cap = ladder_up(CAP_FACTOR * split.model.fe.kappa * disc.lap_bound)
    for it in range(1, MAX_NEWTON + 1):
        D = split.curvature(c, system.theta)
        S, lam = _preconditioner(D, s_cap)

        def jac(v, D=D):
            return a * v - h * M * disc.lap_mu(D * v - kh * disc.lap_c(v))

        def prec(r, S=S, lam=lam):
            counts.solves += 1
            x = implicit_inverse(disc, r, h, M, S, kh, a)
            return x if lam is None else x / lam

        iters = [0]

        def tick(_):
            iters[0] += 1

        delta, info = spla.gmres(spla.LinearOperator((n, n), matvec=jac, dtype=float), -R,
                                 M=spla.LinearOperator((n, n), matvec=prec, dtype=float),
                                 rtol=KRYLOV_RTOL, atol=0.0, restart=KRYLOV_RESTART, maxiter=KRYLOV_CYCLES,
                                 callback=tick, callback_type="pr_norm")
        counts.krylov += iters[0]
        counts.newton += 1
        if not np.all(np.isfinite(delta)):
            raise NewtonFailure("Newton update not finite")
        delta = with_mass(delta, W, 0.0)
        damp = _damping(c, delta, split.model.fe.singular)
        c = c + damp * delta
        size = damp * float(np.max(np.abs(delta)))
        if previous is not None:
            rho = size / previous
        previous = size
        stop = fraction * max(float(np.max(np.abs(c - origin))), floor)
        if damp == 1.0 and (size <= stop or (rho < 1.0 and rho * size <= (1.0 - rho) * stop)):
            counts.newton_max = max(counts.newton_max, it)
            return c, (rho if it > 1 else contraction)
        R = system.residual(c)
        if not np.all(np.isfinite(R)):
            raise NewtonFailure("residual not finite")
    raise NewtonFailure(f"Newton did not converge in {MAX_NEWTON} iterations (last update {size:.3g}, "
                        f"needed {stop:.3g})")
