"""BDF2 and Euler with the log (or quartic) part and the gradient term implicit, the concave part,
which is quadratic, at theta c^{n+1} + (1 - theta) c* (docs/schemes.md): ``implicit`` takes
theta = 1 at every step, the convex-splitting schemes only as far as the step stays convex.

- ``convex-splitting-euler``, first order (Eyre; Chen, Wang, Wang & Wise 2019 for the log):
      c^{n+1} - c^n = h M Lmu [mu_I(c^{n+1}) + mu_E(theta c^{n+1} + (1 - theta) c^n)],
- ``convex-splitting``, variable-step BDF2 with w = h_n / h_{n-1},
  alpha = (1 + 2w)/(1 + w), c* = (1 + w) c^n - w c^{n-1} and an optional Douglas-Dupont term:
      alpha c^{n+1} - (1 + w) c^n + w^2/(1 + w) c^{n-1}
          = h M Lmu [mu_I(c^{n+1}) + mu_E(theta c^{n+1} + (1 - theta) c*) - A h Lc (c^{n+1} - c^n)],

with mu_I = f_c' - kappa Lc and mu_E linear (``splitting``). theta = 1 while the step's
functional stays strictly convex (``Splitting.implicit_weight``; for Euler also while the
energy provably decreases), less beyond. The classical splitting (theta = 0) has a defect
h M Lmu mu_E'(c* - c^{n+1}) that, once the coarsening is slow, dominates BDF2's own
truncation error and limits the step. Each step is one strictly convex problem (for
``implicit`` only below the convexity scale), solved by Newton-GMRES (``newton``): c stays in
(0, 1) at every iterate, mass is exact, and no step is rejected for positivity or energy.

Error estimate without extra nonlinear solves: the local error is the implicit part's
inverse applied to the step's defect,

    le = (alpha - h J_I)^-1 [ -tau + (1 - theta) h M Lmu mu_E'(c* - c^{n+1})
                              - A h^2 M Lmu Lc (c^{n+1} - c^n) ],

where tau = -(h^3/6)((1 + w)/w) c''' is variable-step BDF2's truncation error (c'''
from the difference between the solution and the quadratic predictor through the
last three steps, Milne's device), the second term the splitting defect (exact:
mu_E is linear) and the third the Douglas-Dupont defect; (alpha - h J_I)^-1 is
approximated by the method's resolvent at S = min D, D = f_c'' + theta f_e'' (not below
0: the defects sit in the interfaces, where D is smallest). For Euler, tau =
-(h^2/2) c'' (second divided difference; at the first step from the rates at both
ends). The error is relative to the step's own change, max|le| / max|c^{n+1} - c^n|
(an error per unit step relative to the rate of change): the accumulated error is then
the tolerance times the distance the field has travelled, proportional to the
tolerance, and a scheme that slows the dynamics cannot pass it. An absolute error
per unit time would let a slow coarsening freeze while within tolerance.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..discretization import with_mass
from . import newton
from .control import GROW_MAX, LADDER, SAFETY, SHRINK_MIN, ladder_up
from .model import Model, Trajectory, implicit_inverse, relative_scale
from .splitting import Splitting

CHANGE_FLOOR = 1e-3
ROUNDOFF = 1e-15  # round-off of the divided differences in the estimate, relative to max|c|
NEWTON_FRACTION = 0.1  # the nonlinear solve stops at this fraction of the allowed local error
# Step ratio bound. Variable-step BDF2 is zero-stable below 1 + sqrt 2, but its parasitic root
# w^2/(1 + 2w) is 0.8 at w = 2: steps grown by 2 again and again leave a slowly damped parasite that
# the next step's error estimate sees at every h, so the step collapses; at 1.5 the root is 0.56.
RATIO_MAX = 1.5


def _lagrange_weights(t, ts) -> list[float]:
    """The weights of the Lagrange polynomial through the times ``ts``, evaluated at t."""
    weights = []
    for i, ti in enumerate(ts):
        li = 1.0
        for j, tj in enumerate(ts):
            if j != i:
                li *= (t - tj) / (ti - tj)
        weights.append(li)
    return weights


@numba.njit(cache=True)
def _extrapolations(c0, c1, c2, w, l0, l1, l2):
    """A BDF2 step's c* = (1 + w) c^n - w c^{n-1}, its history term (1 + w) c^n - w^2/(1 + w) c^{n-1},
    and the quadratic predictor l0 c^{n-2} + l1 c^{n-1} + l2 c^n, in one pass over the nodes."""
    star, base, pred = np.empty_like(c0), np.empty_like(c0), np.empty_like(c0)
    lag = w * w / (1.0 + w)
    for i in range(c0.size):
        star[i] = (1.0 + w) * c0[i] - w * c1[i]
        base[i] = (1.0 + w) * c0[i] - lag * c1[i]
        pred[i] = l0 * c2[i] + l1 * c1[i] + l2 * c0[i]
    return star, base, pred


class ConvexEuler:
    """First-order convex splitting with its defect estimate (one nonlinear solve a step)."""

    def __init__(self, model: Model, traj: Trajectory, tolerance: float, douglas_dupont=None):
        self.model, self.traj, self.tol = model, traj, tolerance
        self.split = Splitting(model)
        self.history: list[tuple[float, np.ndarray]] = []
        self._rate0 = None
        self._contraction = 1.0  # of the last Newton solve: lets the next one stop after one update
        disc = model.disc
        self._lu = newton.Factorisation(disc.matrices_exact) if disc.matrices is not None else None
        self._floor_at = (None, 0.0)

    # -- shared pieces ------------------------------------------------------
    def _solve(self, alpha, base, explicit, h, kappa_h, guess, theta, star):
        """Newton from ``guess`` moved to the mass of c^n (extrapolations carry round-off in it)."""
        system = newton.System(self.split, alpha, base, explicit, h, kappa_h, theta, star, self._lu)
        current = self.history[-1][1]
        W = self.model.disc.weights
        guess = with_mass(guess, W, float(W @ current))
        if self.model.inadmissible(guess):
            guess = current
        new, self._contraction = newton.solve(system, guess, current, NEWTON_FRACTION * self.tol,
                                              self._floor(current), self.traj, self._contraction)
        return new

    def _filter_S(self, c, theta) -> float:
        """S of the filter (alpha - h J_I)^-1: min D(c), not below 0. The defects sit where the field
        moves, in the interfaces, where D is smallest; a larger S damps them too much."""
        return ladder_up(max(float(self.split.curvature(c, theta).min()), 0.0))

    def _filtered(self, d, alpha, h, kappa_h, S):
        self.traj.solves += 1
        return implicit_inverse(self.model.disc, d, h, self.model.fe.M, S, kappa_h, alpha, approximate=True)

    def _splitting_defect(self, h, star, new):
        """The defect of the fully explicit concave part (theta = 0); a step's is (1 - theta) of it.
        None for a scheme that never splits (theta = 1 at every step)."""
        if not self.splits:
            return None
        return h * self.model.fe.M * self.model.disc.lap_mu(self.split.explicit_jacobian(star - new))

    def _estimate(self, d_own, d_split, theta, alpha, h, kappa_h, new, c, order):
        """The step's error, le = F d_own + (1 - theta) F d_split (F the filter), relative to the change.

        Both parts are kept (``error_model``) so that the next step is chosen from
        err(h') = (h'/h)^order [e_own + (1 - theta(h')) e_split]: theta falls steeply once h' passes
        the convexity bound, which a single power of h' would not foresee."""
        S = self._filter_S(new, theta)
        le = self._filtered(d_own, alpha, h, kappa_h, S)
        change = self._change(new, c)
        e_own = float(np.abs(le).max()) / change
        e_split, err = 0.0, e_own
        if self.splits:
            le_split = self._filtered(d_split, alpha, h, kappa_h, S)
            e_split = float(np.abs(le_split).max()) / change
            err = float(np.abs(le + (1.0 - theta) * le_split).max()) / change
        self.error_model = (h, e_own, e_split, order)
        return err

    splits = True  # theta < 1 at some steps: the splitting defect is part of the error

    def _theta(self, h, h_previous):
        return self.split.implicit_weight(h)

    def _start_theta(self, h):
        """theta of the Euler steps (the first-order scheme's, and the BDF2 schemes' first two)."""
        return self.split.implicit_weight(h)

    def step_factor(self, h: float, tolerance: float) -> float:
        """The largest h'/h on the ladder 2^(k/4) whose modelled error, with the safety, is within
        the tolerance (``control.SAFETY``, ``GROW_MAX``, ``SHRINK_MIN``)."""
        h0, e_own, e_split, order = self.error_model
        h_previous = self.history[-1][0] - self.history[-2][0] if len(self.history) >= 2 else h0
        for k in range(round(LADDER * math.log2(GROW_MAX)), round(LADDER * math.log2(SHRINK_MIN)) - 1, -1):
            f = 2.0 ** (k / LADDER)
            theta = self._theta(f * h0, h_previous)
            if (f / SAFETY) ** order * (e_own + (1.0 - theta) * e_split) <= tolerance:
                return f
        return SHRINK_MIN

    def _change(self, new, c):
        """max|c^{n+1} - c^n|, with two floors.

        - ``CHANGE_FLOOR`` max|c - mean c|: a step that moves the field by less than this is
          held to an absolute error instead (tolerance x the floor). Nodes pinned ever closer to
          0 or 1 by the log (1 - c falling exponentially, at 1e-7 and below) otherwise demand a
          relative accuracy of their own tiny change that no step can meet.
        - round-off: le comes from divided differences of c, whose round-off is a few eps max|c|
          however small the change.
        """
        return max(float(np.abs(new - c).max()), self._floor(c))

    def _floor(self, c) -> float:
        """The floor of ``_change`` at c^n; kept for the state it was taken at, which the solve, the
        estimate and every retried trial of a step ask for."""
        if self._floor_at[0] is not c:
            self._floor_at = (c, max(ROUNDOFF * float(np.max(np.abs(c))) / self.tol, CHANGE_FLOOR * relative_scale(c)))
        return self._floor_at[1]

    # -- the first-order step ----------------------------------------------
    def euler(self, c, h):
        kappa = self.model.fe.kappa
        theta = self._start_theta(h)
        if len(self.history) >= 2:
            (t1, c1), (t0, _) = self.history[-2:]
            h1 = t0 - t1
            new = self._solve(1.0, c, self.split.explicit(c), h, kappa, c + (h / h1) * (c - c1), theta, c)
            c2 = 2.0 * ((new - c) / h - (c - c1) / h1) / (h + h1)
        else:
            new = self._solve(1.0, c, self.split.explicit(c), h, kappa, c, theta, c)
            if self._rate0 is None:
                self._rate0 = self.model.rate(c)
            c2 = (self.model.rate(new) - self._rate0) / h
        err = self._estimate(0.5 * h * h * c2, self._splitting_defect(h, c, new), theta, 1.0, h, kappa, new, c, 1)
        return new, err, None

    def trial(self, c, h):
        try:
            return self.euler(c, h)
        except newton.NewtonFailure as exc:
            return None, math.inf, f"nonlinear solve: {exc}"

    def accepted(self, t, c):
        self.history = (self.history + [(t, c)])[-3:]

    def max_step(self) -> float:
        return math.inf


class ConvexBDF2(ConvexEuler):
    """Variable-step convex-splitting BDF2 with the Douglas-Dupont term; Euler for the first two steps;
    step ratio at most ``RATIO_MAX``."""

    def __init__(self, model, traj, tolerance, douglas_dupont=None):
        super().__init__(model, traj, tolerance)
        self.A = self.split.douglas_dupont() if douglas_dupont is None else float(douglas_dupont)

    def _theta(self, h, h_previous):
        w = h / h_previous
        return self.split.implicit_weight(h, (1 + 2 * w) / (1 + w), energy_bound=False)

    def bdf2(self, c0, h):
        disc, M, kappa = self.model.disc, self.model.fe.M, self.model.fe.kappa
        (t2, c2), (t1, c1), (t0, _) = self.history
        h1, h2 = t0 - t1, t1 - t2
        w = h / h1
        alpha = (1 + 2 * w) / (1 + w)
        star, base, pred = _extrapolations(c0, c1, c2, w, *_lagrange_weights(t0 + h, (t2, t1, t0)))
        kappa_h = kappa + self.A * h
        explicit = self.split.explicit(star)
        if self.A:
            explicit = explicit + self.A * h * disc.lap_c(c0)
        theta = self._theta(h, h1)
        guess = pred if self.model.inadmissible(pred) is None else star
        new = self._solve(alpha, base, explicit, h, kappa_h, guess, theta, star)
        # tau's (h^3/6)((1 + w)/w) c''' with c''' = 6 (c^{n+1} - pred) / (h (h + h1)(h + h1 + h2))
        d = (h ** 3 * (1 + w) / w / (h * (h + h1) * (h + h1 + h2))) * (new - pred)
        if self.A:
            d = d - self.A * h * h * M * disc.lap_mu(disc.lap_c(new - c0))
        err = self._estimate(d, self._splitting_defect(h, star, new), theta, alpha, h, kappa_h, new, c0, 2)
        return new, err, None

    def trial(self, c, h):
        try:
            return self.bdf2(c, h) if len(self.history) >= 3 else self.euler(c, h)
        except newton.NewtonFailure as exc:
            return None, math.inf, f"nonlinear solve: {exc}"

    def max_step(self) -> float:
        if len(self.history) < 2:
            return math.inf
        return RATIO_MAX * (self.history[-1][0] - self.history[-2][0])


class ImplicitBDF2(ConvexBDF2):
    """Variable-step BDF2 with the whole of mu implicit: theta = 1 at every step, no splitting defect.

    Past the convexity scale (``Splitting.implicit_weight`` < 1) a step's functional is no longer
    provably convex, so neither uniqueness nor energy decrease is guaranteed; Newton starts from the
    quadratic predictor, which lies within the local error of the solution that continues the
    trajectory, and a step whose Newton iteration fails is retried at a quarter of the step (the
    driver's rule), down to below the convexity scale, where the problem is convex again. The convex-splitting BDF2 lets theta fall past that scale, and its splitting
    defect, not BDF2's own truncation error, then limits the step (docs/schemes.md, "implicit").
    """

    splits = False

    def _theta(self, h, h_previous):
        return 1.0

    def _start_theta(self, h):
        return 1.0

