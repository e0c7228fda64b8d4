"""Newton-Krylov for the nonlinear system of one implicit or convex-splitting step, on the contract alone.

A step asks for c with

    R(c) = alpha c - base - h M Lmu [mu_I(c) + E] = 0,   mu_I(c) = f_c'(c) - kappa_h Lc c,

(E the explicit part of mu, kappa_h = kappa plus the Douglas-Dupont term), whose
Jacobian is J v = alpha v - h M Lmu (D v - kappa_h Lc v) with D = f_c''(c) + theta f_e''
(negative in the interfaces where the step is implicit inside the spinodal). J is the
resolvent's operator with a *variable* S = D; the method's resolvent at one constant S
(rounded up on the ladder 2^(k/4)) between the interfaces' D and the bulk phases', with the
update scaled where D exceeds S (``_preconditioner``),

    P^-1 r = Lambda^-1 solve(h M S / alpha, h M kappa_h / alpha, r / alpha),

preconditions GMRES: this module's own on the preconditioned system, scipy's where a sparse LU of the
Jacobian preconditions it (docs/schemes.md says how it was chosen and where it is weak).

For the log potential each node's update delta is applied in its distance d to the boundary
it moves towards (``_update``): d + delta while that keeps half of d, Newton's step in ln d
beyond. Near the solution that is Newton's method in c; where a bulk phase falls towards 0 by
decades in one step it is Newton's method in ln c, exact for the entropy term (kT ln c is
linear in ln c); and every iterate, and so the accepted solution, is inside (0, 1) by
construction. (Damping the whole update so that no node crosses 0 or 1 let the one node nearest
the boundary hold every other node to a tiny step: Newton crawled on sharp starts and deep
quenches.) The mass the map adds is taken back along c (1 - c), which keeps the iterate inside
(0, 1); an update's weighted mean is removed (R has none), so mass is exactly that of the
initial guess.
The iteration stops when the error left, estimated from the largest update and the
contraction of the updates, is below ``fraction`` of the step's change max|c - origin|
(origin = c^n), or of ``floor`` when the change is smaller (the error estimate's own floor).
An update is measured node by node in what it moves the chemical potential by, D delta / S_cap
where D exceeds the preconditioner's cap S_cap (the bulk phases of a deep quench), delta
elsewhere: a bulk phase a decade too close to 0 is a tiny error in c and a large one in mu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy import sparse
from scipy.linalg import get_blas_funcs
from scipy.sparse import linalg as spla

from ..discretization import with_mass
from .control import ladder_up
from .model import implicit_inverse
from .splitting import Splitting

# GMRES's relative tolerance for the first update: KRYLOV_RTOL_FIRST where D stays below the preconditioner's
# cap, tightened by cap / max D where a bulk phase's D exceeds it (the Lambda scaling shrinks those rows in the
# norm GMRES stops on by that factor), down to KRYLOV_RTOL (``_first_rtol``); later updates are asked for
# FORCING x the stop over the last update, within [KRYLOV_RTOL_MIN, the first's]
KRYLOV_RTOL_FIRST = 0.1
KRYLOV_RTOL = 1e-2
KRYLOV_RTOL_MIN = 1e-4
FORCING = 0.1
# Where no bulk D exceeds LU_BULK x the cap, GMRES on the resolvent stops on the preconditioned residual alone,
# asked for this fraction of the tolerance; beyond it, also on J's own residual (``jacobian_solve``)
UNCHECKED = 0.5
KRYLOV_RESTART = 40
# a Gram-Schmidt pass that leaves less than this share of the vector's norm is repeated (PETSc's GMRES
# never repeats it by default; a pass that keeps a tenth of the norm loses at most ten units of round-off)
REORTHOGONALISE = 0.1
KRYLOV_CYCLES = 5
MAX_NEWTON = 12
# GMRES iterations a stale factorisation of the Jacobian may take before it is made anew, and its tolerance
# against the one asked where the factorised matrices are the method's own (``Factorisation``)
STALE_ITERATIONS = 20
STALE_RTOL = 1e-3
CAP_FACTOR = 1.0  # S is capped at CAP_FACTOR kappa lap_bound
# Newton's contraction measured in mu above which, while the one in c is below it, the iteration turns to
# the Jacobian's factorisation
LU_CONTRACTION = 0.5
# ... and the largest update in mu at least this many times the largest in c (so it sits where D is that
# many times the cap: a bulk phase). SPH's cap is 7.2 on the paper's scene, whose bulk D is 21: without this,
# its ordinary slow Newton solves turned to the factorisation and the run took three times as long
LU_BULK = 4.0
SPREAD_MAX = 100.0  # |min D| is taken no smaller than max D / SPREAD_MAX in the choice of S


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
    lu: Factorisation | None = None   # the run's Jacobian factorisation, where the resolvent fell short

    def residual(self, c):
        disc, M = self.split.model.disc, self.split.model.fe.M
        mu = self.split.dfc(c) - self.kappa_h * disc.lap_c(c) + self.explicit
        if self.theta:
            mu = mu + self.theta * self.split.explicit_jacobian(c - self.star)
        return self.alpha * c - self.base - self.h * M * disc.lap_mu(mu)


def s_cap(model) -> float:
    """``CAP_FACTOR`` kappa lap_bound on the ladder: the largest S the preconditioner takes, and the scale of
    D below which an update is measured in c alone (``solve``)."""
    return ladder_up(CAP_FACTOR * model.fe.kappa * model.disc.lap_bound)


def _first_rtol(D, s_cap) -> float:
    """GMRES's relative tolerance for a step's first Newton update (``KRYLOV_RTOL_FIRST`` and the
    constants beside it).

    The first update's size is about the predictor's error, a few times the step's local error, and
    the stop a tenth of that error: a tenth of the update is as close as the first update needs to
    be (on the paper's scene a looser one cost more steps, a tighter one more iterations). In a bulk
    phase whose D exceeds the cap, GMRES sees the update's error shrunk by cap / D, so it is asked
    for that much more, down to ``KRYLOV_RTOL``: at 0.1 there, the kT = 0.1 quench's Newton turned
    to the factorisation hundreds of times."""
    d_max = float(D.max())
    return KRYLOV_RTOL_FIRST if d_max <= s_cap else max(KRYLOV_RTOL, KRYLOV_RTOL_FIRST * s_cap / d_max)


def _near_enough(disc, D, s_cap) -> bool:
    """Whether the method's own Jacobian (``Discretization.jacobian``, within ``jacobian_tol`` of J in norm)
    may stand in for J: where its error, relative in each mode, is amplified by at most max D / s_cap and
    stays within GMRES's tightest tolerance. The amplification is where a bulk phase's D exceeds the cap:
    J's error in the bulk rows, about jacobian_tol D_max a mode, reaches the interfaces' rows, where J is
    about kh lambda ~ s_cap at the shortest waves. On the seed's periodic scene max D stays within 4.6 s_cap;
    on a quench at kT = 0.05 it is decades above it, and there the near Jacobian took three times the
    Krylov iterations."""
    return disc.jacobian_tol * max(float(D.max()), 0.0) <= KRYLOV_RTOL_MIN * s_cap


def _preconditioner(D, s_cap):
    """The resolvent's S and the diagonal scaling Lambda of the Newton preconditioner.

    D = f_c'' runs from its least value in the interfaces (negative inside the spinodal) to the
    bulk phases' (kT / c there: decades above it on a deep quench). A resolvent at one S is
    exact only where D = S. Scaling the update by Lambda = max(D, S)/S turns D into min(D, S)
    where D > S (the bulk, where D dominates the operator), so one resolvent serves the bulk and
    the interfaces: its relative error is about (S - D)/S in the interfaces and the Lambda scaling
    of the other terms in the bulk. S is the geometric mean of the two ends, sqrt(|min D| max D),
    which balances the two; |min D| is taken no smaller than max D / ``SPREAD_MAX`` (a field whose D
    just touches 0 somewhere). S is capped at ``CAP_FACTOR`` kappa lap_bound: above it the gradient
    term no longer competes with D at any resolved wavenumber. Where max D <= 0 (the whole field
    inside the spinodal, early in a quench) S = 0.
    """
    d_max = float(D.max())
    if d_max <= 0:
        return 0.0, None
    d_min = max(abs(float(D.min())), d_max / SPREAD_MAX)
    S = min(ladder_up(math.sqrt(d_min * d_max)), s_cap)
    return S, (None if d_max <= S else np.maximum(D, S) / S)


# ln of the smallest factor by which one iteration may shrink a node's distance to 0 or 1 (a trust
# region): the Krylov solution's error is absolute, so at a node deep in a bulk phase it can be many
# times the node's distance to the boundary, and e^(delta/c) would carry it decades past the solution
LOG_SHRINK_MIN = -3.0
TINY, ONE_BELOW = np.finfo(float).tiny, np.nextafter(1.0, 0.0)
# An update cannot be smaller than the round-off of the residual it corrects: measured on fields that
# decay to uniform (free surfaces, c0 = 0.07 outside the spinodal), the last updates jitter at 4-8 eps
# max|c|, which a stop at 4 eps never met (the step then shrank to dt_min and the run read "diverged")
ROUNDOFF = 64 * np.finfo(float).eps


def _update(c, delta, W, singular: bool) -> tuple[np.ndarray, float]:
    """The iterate after the Newton update delta (of zero weighted mean), and how far it is from
    c + delta.

    For the log potential, with d the distance to the boundary a node moves towards (c moving
    down, 1 - c moving up) and x = -|delta| / d: d (1 + x) while that keeps at least half of d,
    d e^(x + 1/2) / 2 beyond (Newton's step in ln d, continuous at x = -1/2), so no node reaches 0 or
    1; the mass that adds is removed along c (1 - c), which keeps the iterate inside (0, 1) (to
    round-off: the iterate is clipped to the doubles strictly inside)."""
    if not singular:
        return c + delta, 0.0
    new, bent, q = _log_update(c, delta, W)
    if not abs(q) < 0.5:  # c (1 - q (1 - c)) and its mirror stay inside (0, 1) for |q| < 1
        raise NewtonFailure(f"the update's mass cannot be restored inside (0, 1) (shift {q:.3g})")
    return new, bent


@numba.njit(cache=True)
def _log_update(c, delta, W):
    """``_update``'s map for the log potential in two passes over the nodes: the new iterate, its largest
    distance from c + delta, and the mass shift q (the iterate is only meaningful for |q| < 0.5)."""
    new = np.empty_like(c)
    excess, weight = 0.0, 0.0
    for i in range(c.size):
        down = delta[i] < 0.0
        d = c[i] if down else 1.0 - c[i]
        x = -abs(delta[i]) / d
        d_new = d * (1.0 + x) if x >= -0.5 else 0.5 * d * math.exp(max(x + 0.5, LOG_SHRINK_MIN))
        new[i] = d_new if down else 1.0 - d_new
        excess += W[i] * (new[i] - c[i])
        weight += W[i] * new[i] * (1.0 - new[i])
    q = excess / weight
    bent = 0.0
    if abs(q) < 0.5:
        for i in range(c.size):
            # 1 - c cannot fall below the spacing of doubles below 1, or c rounds to 1
            new[i] = min(max(new[i] - q * new[i] * (1.0 - new[i]), TINY), ONE_BELOW)
            bent = max(bent, abs(new[i] - c[i] - delta[i]))
    return new, bent, q


@numba.njit(cache=True)
def _measures(new, c, origin, D, cap):
    """In one pass: the largest update in mu's units, max |new - c| max(D, cap) / cap, and in c,
    max |new - c|; the step's change so far, max |new - origin|; and max |new|."""
    size, size_c, change, top = 0.0, 0.0, 0.0, 0.0
    for i in range(c.size):
        step = abs(new[i] - c[i])
        size = max(size, step * max(D[i], cap) / cap)
        size_c = max(size_c, step)
        change = max(change, abs(new[i] - origin[i]))
        top = max(top, abs(new[i]))
    return size, size_c, change, top


def _gmres(jac, rhs, prec, rtol, counts, iterations: int = KRYLOV_RESTART * KRYLOV_CYCLES
           ) -> tuple[np.ndarray, bool]:
    """GMRES (scipy) on J x = rhs with the preconditioner ``prec``: x, and whether it reached ``rtol``.

    Left-preconditioned (scipy's ``M``), so the iteration stops on the preconditioned residual P^-1 r,
    which approximates the update's error, as well as on r; stopping on r alone (right preconditioning)
    leaves the bulk's rows unsolved on deep quenches (docs/schemes.md)."""
    n = rhs.size
    iters = [0]

    def tick(_):
        iters[0] += 1

    restart = min(KRYLOV_RESTART, iterations)
    x, info = spla.gmres(spla.LinearOperator((n, n), matvec=jac, dtype=float), rhs,
                         M=spla.LinearOperator((n, n), matvec=prec, dtype=float),
                         rtol=rtol, atol=0.0, restart=restart, maxiter=max(iterations // restart, 1),
                         callback=tick, callback_type="pr_norm")
    counts.krylov += iters[0]
    if not np.all(np.isfinite(x)):
        raise NewtonFailure("Krylov solution not finite")
    return x, info == 0


def _gmres_preconditioned(op, rhs, rtol, counts, cycles: int = KRYLOV_CYCLES) -> tuple[np.ndarray, bool]:
    """GMRES(``KRYLOV_RESTART``) on A x = rhs for a system that is preconditioned already (``op`` = A =
    Lambda^-1 P^-1 J): x, and whether the residual reached ``rtol`` |rhs| within ``cycles`` cycles.

    The iterations scipy's GMRES takes with no ``M``, at a fraction of its cost where a solve takes a
    few iterations of a cheap operator: scipy evaluates the true residual b - A x after every cycle,
    one more operator evaluation than the iterations (a fifth of them on the paper's scene), and it
    updates the Givens rotations and the Gram-Schmidt sums element by element. Here the Arnoldi
    residual, exact in exact arithmetic, decides, and the true one is formed only to restart; the
    basis is orthogonalised by classical Gram-Schmidt (two matrix products), applied a second time
    where the first cancelled nearly all of the vector (``REORTHOGONALISE``; Kahan's "twice is enough")."""
    beta0 = float(np.linalg.norm(rhs))
    x = np.zeros_like(rhs)
    if beta0 == 0.0:
        return x, True
    # w -= basis^T h in place (numpy's would make a temporary of w's size)
    subtract = get_blas_funcs("gemv", (rhs,))
    goal, r, beta = rtol * beta0, rhs, beta0
    V = np.empty((KRYLOV_RESTART + 1, rhs.size))
    R = np.zeros((KRYLOV_RESTART, KRYLOV_RESTART))
    for cycle in range(cycles):
        np.multiply(r, 1.0 / beta, out=V[0])
        g, rotations = [beta], []
        for j in range(KRYLOV_RESTART):
            w = op(V[j])
            counts.krylov += 1
            basis = V[: j + 1]
            size = math.sqrt(w @ w)
            h = basis @ w
            subtract(-1.0, basis.T, h, beta=1.0, y=w, overwrite_y=True)
            norm_w = math.sqrt(max(size * size - float(h @ h), 0.0))  # Pythagoras, while little cancels
            if not norm_w >= REORTHOGONALISE * size:  # most of w cancelled: a second pass, and its norm
                again = basis @ w
                subtract(-1.0, basis.T, again, beta=1.0, y=w, overwrite_y=True)
                h += again
                norm_w = math.sqrt(w @ w)
            if not math.isfinite(norm_w):
                raise NewtonFailure("Krylov solution not finite")
            column = h.tolist()
            for k, (cs, sn) in enumerate(rotations):
                column[k], column[k + 1] = cs * column[k] + sn * column[k + 1], cs * column[k + 1] - sn * column[k]
            rho = math.hypot(column[j], norm_w)
            if rho == 0.0:  # A is singular on the Krylov space: x is the best it holds
                break
            cs, sn = column[j] / rho, norm_w / rho
            rotations.append((cs, sn))
            column[j] = rho
            R[: j + 1, j] = column
            g[j], residual = cs * g[j], -sn * g[j]
            g.append(residual)
            if abs(residual) <= goal or norm_w == 0.0:
                break
            np.multiply(w, 1.0 / norm_w, out=V[j + 1])
        k = len(rotations)
        x += np.linalg.solve(R[:k, :k], g[:k]) @ V[:k]  # R is upper triangular and small
        if abs(g[k]) <= goal:
            return x, True
        if cycle < cycles - 1:
            r = rhs - op(x)
            beta = float(np.linalg.norm(r))
    return x, False


def _gmres_checked(jac, pjac, prec, rhs, rtol, counts) -> tuple[np.ndarray, bool]:
    """GMRES on P^-1 J x = P^-1 rhs with ``pjac`` = P^-1 J (``operators``: one operator where the resolvent
    is exact), stopped as scipy's left-preconditioned GMRES on (``jac``, ``prec``) stops: on the
    preconditioned residual, then, after each cycle, on the residual of J itself, restarting with a tighter
    inner tolerance while that is above ``rtol`` (the same iterations as scipy's)."""
    goal = rtol * float(np.linalg.norm(rhs))
    x, converged = _gmres_preconditioned(pjac, prec(rhs), rtol, counts, cycles=1)
    factor = 1.0
    for _ in range(KRYLOV_CYCLES - 1):
        r = rhs - jac(x)
        size = float(np.linalg.norm(r))
        if size <= goal:
            return x, True
        # scipy's rule: an inner pass that left r above its goal is asked for a quarter as much again
        factor = 0.25 * factor if converged else min(1.0, 1.5 * factor)
        dx, converged = _gmres_preconditioned(pjac, prec(r), min(factor, goal / size), counts, cycles=1)
        x = x + dx
    return x, float(np.linalg.norm(rhs - jac(x))) <= goal


class Factorisation:
    """The last sparse LU of Newton's Jacobian in a run, J = a I - h M (Lmu D - kh Lmu Lc), from the
    method's ``matrices`` (so only for a method that offers them): J itself where they are the
    method's operators (``matrices_exact``), a sparse approximation where they are not. Kept between
    solves: a Jacobian of an earlier step (another D, another step) still preconditions the next ones
    within ``STALE_ITERATIONS`` GMRES iterations, until it does not and is made anew.

    Where the matrices are the method's own, a fresh factorisation solves exactly and Newton converges
    as exact Newton does; a stale one is held to that (``STALE_RTOL`` x the asked tolerance) and applied
    in the chemical potential's units. With Lambda = max(D, cap) / cap the Jacobian of w = Lambda x,
    J Lambda^-1, has bulk columns a cap / D - h M Lmu (cap - kh Lc cap / D), which hardly depend on D once
    D is many times the cap, where J itself has h M Lmu D, and a bulk phase's D = kT / c moves by decades
    between the steps of a deep quench. So J_new is preconditioned by Lambda_new^-1 (J_old Lambda_old^-1)^-1
    = Lambda_new^-1 Lambda_old J_old^-1, exactly J_new^-1 for a fresh one. Unscaled, a stale factorisation
    rarely met the tighter tolerance; at the asked one, Newton took twice the iterations (docs/schemes.md).
    A stand-in solves to the asked tolerance only, fresh or stale, and is applied as it is: scaled, its
    solves took more iterations, the fresh ones too."""

    def __init__(self, exact: bool):
        self.exact = exact
        self._solve = None
        self._weight = None   # max(D, cap) of the factorised Jacobian

    @property
    def made(self) -> bool:
        return self._solve is not None

    def refresh(self, disc, a: float, hM: float, kh: float, D, cap: float, counts):
        Lmu, LmuLc = disc.matrices()
        J = a * sparse.identity(disc.n, format="csc") - hM * (Lmu @ sparse.diags_array(D)) + (hM * kh) * LmuLc
        self._solve = spla.splu(J.tocsc(), permc_spec="MMD_AT_PLUS_A").solve
        self._weight = np.maximum(D, cap)
        counts.factorisations += 1

    def gmres(self, jac, rhs, D, cap: float, rtol: float, counts, iterations: int = KRYLOV_RESTART * KRYLOV_CYCLES
              ) -> tuple[np.ndarray, bool]:
        """x with J x = rhs for the Jacobian ``jac`` at D, by GMRES preconditioned by the factorisation: x,
        and whether it reached its tolerance (the class's docstring)."""
        solve = self._solve
        if not self.exact:
            return _gmres(jac, rhs, solve, rtol, counts, iterations)
        ratio = self._weight / np.maximum(D, cap)
        return _gmres(jac, rhs, lambda r: solve(r) * ratio, STALE_RTOL * rtol, counts, iterations)


def operators(model, a: float, h: float, kh: float, D, counts, S: float = 0.0, lam=None, near: bool = False):
    """Newton's Jacobian J v = a v - h M Lmu (D v - kh Lc v) (``Discretization.newton_jacobian``; with
    ``near``, the method's own operator near J where it has one); the preconditioner
    prec r = Lambda^-1 (a - h M Lmu (S - kh Lc))^-1 r by the method's resolvent (``_preconditioner``'s S
    and Lambda, None: 1); and, where that resolvent inverts its operator P exactly (``exact_resolvent``),
    prec J evaluated as one operator: J = P - h M Lmu (D - S), so

        prec J v = Lambda^-1 [v - P^-1 h M Lmu ((D - S) v)],

    one resolvent of a Laplacian (``Discretization.resolvent_of_laplacian``: one transform pair where the
    method diagonalises both), where J and then prec cost three Laplacians and one resolvent; elsewhere
    prec(jac(v)) as written."""
    disc, M = model.disc, model.fe.M
    scale = 1.0 if lam is None else 1.0 / lam
    jac = disc.newton_jacobian(a, h * M, D, kh, near)

    def prec(r):
        counts.solves += 1
        return scale * implicit_inverse(disc, r, h, M, S, kh, a, approximate=True)

    if not disc.exact_resolvent:
        def composed(v):
            return prec(jac(v))

        return jac, prec, composed
    of_lap, hM = disc.resolvent_of_laplacian, h * M
    a_S, b_S, weight = hM * S / a, hM * kh / a, (hM / a) * (D - S)

    def pjac(v):
        counts.solves += 1
        out = v - of_lap(a_S, b_S, weight * v)
        return out if lam is None else out * scale

    return jac, prec, pjac


def jacobian_solve(model, a: float, h: float, kh: float, D, rhs, counts, rtol: float,
                   lu: Factorisation | None = None, factorise: bool = False):
    """x with J x = rhs, J v = a v - h M Lmu (D v - kh Lc v): Newton's update.

    GMRES to ``rtol`` preconditioned by the resolvent at one S with the diagonal scaling of
    ``_preconditioner``. Where that does not reach ``rtol`` (the variable D of a deep quench,
    whose bulk phases lie decades closer to 0 and 1 than the resolvent at one S sees) and there is
    a ``lu`` (the method offers ``matrices``), GMRES is preconditioned by a sparse LU of J instead, and
    from then on the run's solves go to the factorisation: its last one while that converges
    within ``STALE_ITERATIONS``, a new one at this J otherwise (one iteration where the matrices
    are the method's own). ``factorise`` goes to the factorisation without trying the resolvent
    (``solve`` asks for it where the resolvent's GMRES converges but leaves the bulk's rows
    unsolved). The resolvent comes first because a factorisation costs ten and more of its GMRES
    solves where those converge (docs/schemes.md has the numbers).

    GMRES runs on the preconditioned system itself (``operators``: one operator where the resolvent
    inverts its own operator exactly, prec after J elsewhere) and stops on its residual, Lambda^-1 P^-1 r,
    asked for ``UNCHECKED`` of ``rtol``;
    except where a bulk phase's D exceeds ``LU_BULK`` x the cap: there the scaling hides the bulk's rows,
    and the residual of J is held to ``rtol`` too, as scipy's left-preconditioned GMRES does
    (``_gmres_checked``)."""
    disc, jac, cap = model.disc, None, s_cap(model)
    near = _near_enough(disc, D, cap)
    if lu is not None and lu.made:
        jac = operators(model, a, h, kh, D, counts, near=near)[0]
        x, converged = lu.gmres(jac, rhs, D, cap, rtol, counts, STALE_ITERATIONS)
    elif factorise and lu is not None:
        converged = False
    else:
        jac, prec, pjac = operators(model, a, h, kh, D, counts, *_preconditioner(D, cap), near=near)
        if float(D.max()) > LU_BULK * cap:
            x, converged = _gmres_checked(jac, pjac, prec, rhs, rtol, counts)
        else:
            x, converged = _gmres_preconditioned(pjac, prec(rhs), UNCHECKED * rtol, counts)
    if converged or lu is None:
        return x
    jac = jac or operators(model, a, h, kh, D, counts, near=near)[0]
    lu.refresh(disc, a, h * model.fe.M, kh, D, cap, counts)
    x, _ = lu.gmres(jac, rhs, D, cap, rtol, counts)
    return x


def solve(system: System, guess: np.ndarray, origin: np.ndarray, fraction: float, floor: float, counts,
          contraction: float = 1.0) -> tuple[np.ndarray, float]:
    """Damped Newton-GMRES from ``guess`` (admissible, of the right mass) to an error below ``stop``.

    The error left after an update of size s is about rho s / (1 - rho), rho the contraction of the
    updates (Hairer & Wanner's test): measured from the second iteration on, and at the first taken
    from the previous step's solve (``contraction``; 1 = unknown, so at least two iterations).
    Returns the solution and the last contraction measured.

    Inexact Newton with a forcing term in the manner of Eisenstat and Walker: the first update is
    solved to ``_first_rtol`` (0.1, less in a deep bulk), each later one to ``FORCING`` times the
    stop over the last update's size, so that the linear error stays below the stop the iteration
    is closing on. A fixed 1e-2 held deep quenches above it: on kT = 0.05 the updates cycled at
    interface nodes for all iterations, where the same systems solved to 1e-8 converge in two. In a
    bulk phase the residual moves with ln c only by about h M kT |Lmu_ii|, so a small linear error
    there moves ln c, and with it the chemical potential kT ln c the interface next to it sees, by a
    lot.

    Updates are measured in mu's units in the bulk (the module's docstring), and where the
    iteration contracts in c but not in those units (contraction above ``LU_CONTRACTION`` in mu,
    below it in c, the largest update in mu ``LU_BULK`` times the largest in c), the resolvent's GMRES
    is leaving the bulk's rows unsolved: the left
    preconditioner's Lambda scaling shrinks them in the norm GMRES stops on. The iteration then
    goes on with the Jacobian's factorisation. Without this, runs that never fell short of
    GMRES's tolerance never factorised, and their bulk's ln c wandered by up to two decades
    between outputs at kT = 0.07 (docs/schemes.md).
    """
    split = system.split
    W = split.model.disc.weights
    a, h, kh = system.alpha, system.h, system.kappa_h
    c = guess.copy()
    R = system.residual(c)
    cap = s_cap(split.model)
    rho, previous, first = contraction, None, None
    factorise = False
    for it in range(1, MAX_NEWTON + 1):
        D = split.curvature(c, system.theta)
        if first is None:
            rtol = first = _first_rtol(D, cap)
        delta = jacobian_solve(split.model, a, h, kh, D, -R, counts, rtol, system.lu, factorise)
        counts.newton += 1
        delta = with_mass(delta, W, 0.0)
        updated, bent = _update(c, delta, W, split.model.fe.singular)
        size, size_c, change, top = _measures(updated, c, origin, D, cap)
        c = updated
        if previous is not None:
            rho, rho_c = size / previous, size_c / previous_c
            # converging in c but not in mu, the largest update in mu in a bulk phase: the bulk's rows are
            # what the resolvent leaves unsolved
            factorise = factorise or (rho > LU_CONTRACTION >= rho_c and size > LU_BULK * size_c
                                      and system.lu is not None)
        previous, previous_c = size, size_c
        # no iterate is closer to the solution than a few units in the last place of c
        stop = max(fraction * max(change, floor), ROUNDOFF * top)
        # an update the log map bent by more than the error allowed was not Newton's in c: the
        # contraction says nothing about it, the next iteration measures it
        if bent <= stop and (size <= stop or (rho < 1.0 and rho * size <= (1.0 - rho) * stop)):
            counts.newton_max = max(counts.newton_max, it)
            return c, (rho if it > 1 else contraction)
        rtol = min(first, max(KRYLOV_RTOL_MIN, FORCING * stop / size))
        R = system.residual(c)
        if not np.all(np.isfinite(R)):
            raise NewtonFailure("residual not finite")
    raise NewtonFailure(f"Newton did not converge in {MAX_NEWTON} iterations (last update {size:.3g}, "
                        f"needed {stop:.3g})")
