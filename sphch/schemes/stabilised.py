"""Linearly stabilised schemes, kept for comparison (docs/schemes.md).

- ``semi-implicit-euler``: (c^{n+1} - c^n)/h = M Lmu [f0'(c^n) + g(c^n) + S (c^{n+1} - c^n)
  - kappa Lc c^{n+1}], energy stable for S >= max f0''/2 (Shen & Yang 2010);
- ``semi-implicit``: variable-step BDF2 with f0' at c* = (1 + w) c^n - w c^{n-1} and
  S (c^{n+1} - c*), S >= max f0''.

One resolvent call a solve; error by step doubling (three solves a step). Their
weakness is the stabilisation lag: S slows a mode of wavenumber k by 1 + h M S k^2, and
both halves of a doubled step share it, so doubling cannot see it. Each accepted
step therefore also measures the lag itself, the stabilisation defect
h M Lmu S (c^{n+1} - c*) passed through the scheme's own resolvent, against the
tolerance; ``Trajectory.lag_max`` keeps the largest ratio, and a run whose lag
exceeded its tolerance ends as failed ("stabilisation lag"), not ok.
"""

from __future__ import annotations

import math

import numpy as np

from .control import ladder_up
from .model import Model, Trajectory, implicit_inverse, relative_scale


def _relative_error(fine, coarse) -> float:
    return float(np.max(np.abs(fine - coarse))) / relative_scale(fine)


class _Stabilised:
    """The linear algebra both stabilised schemes share."""

    order = 1

    def __init__(self, model: Model, traj: Trajectory, tolerance: float, S: float | None):
        self.model, self.traj, self.tol, self.auto = model, traj, tolerance, S is None
        self.S = 0.0 if S is None else S
        self.M, self.kappa = model.fe.M, model.fe.kappa
        self.exponent = 1.0 / (self.order + 1)
        self.lag = 0.0

    def follow(self, c) -> None:
        """'auto': S follows max f0'' over the binodal range and the range of c reached, never lowered."""
        if self.auto:
            need = self.model.fe.stabilization(self.order, (float(np.min(c)), float(np.max(c))))
            if need > self.S:
                self.S = ladder_up(need)
        self.traj.stabilization = self.S

    def explicit_part(self, c):
        return self.model.disc.lap_mu(self.model.fe.df0(c) + self.model.wall_term(c) - self.S * c)

    def resolve(self, base, Le, h):
        self.traj.solves += 1
        return implicit_inverse(self.model.disc, base + h * self.M * Le, h, self.M, self.S, self.kappa)

    def lag_of(self, new, star, h, alpha=1.0) -> float:
        """The stabilisation defect's local error (per step, as their tolerance is), over the tolerance."""
        disc, M = self.model.disc, self.M
        d = h * M * disc.lap_mu(self.S * (new - star))
        self.traj.solves += 1
        le = implicit_inverse(disc, d, h, M, self.S, self.kappa, alpha)
        return float(np.max(np.abs(le))) / (relative_scale(new) * self.tol)

    def euler_doubling(self, c, h):
        inadmissible = self.model.inadmissible
        Le = self.explicit_part(c)
        full = self.resolve(c, Le, h)
        half = self.resolve(c, Le, h / 2)
        why = inadmissible(half)
        if why:
            return None, math.inf, why
        two = self.resolve(half, self.explicit_part(half), h / 2)
        why = inadmissible(two) or inadmissible(full)
        if why:
            return None, math.inf, why
        self.lag = self.lag_of(two, c, h)
        return two, _relative_error(two, full), None

    trial = euler_doubling

    def accepted(self, t, c):
        self.follow(c)
        self.traj.lag_max = max(self.traj.lag_max, self.lag)

    def max_step(self) -> float:
        return math.inf


class EulerStepper(_Stabilised):
    """First-order linearly stabilised Euler, error by step doubling."""


class BDF2Stepper(_Stabilised):
    """Variable-step linearly stabilised BDF2, error by step doubling (Richardson: difference / 3).

    The first step is stabilised Euler (doubled); the step ratio stays <= 2.
    """

    order = 2

    def __init__(self, model, traj, tolerance, S):
        super().__init__(model, traj, tolerance, S)
        self.history: list[tuple[float, np.ndarray]] = []

    def _bdf2(self, prev, cur, h):
        (t1, c1), (t0, c0) = prev, cur
        w = h / (t0 - t1)
        alpha = (1 + 2 * w) / (1 + w)
        star = (1 + w) * c0 - w * c1
        why = self.model.inadmissible(star)
        if why:
            return None, "extrapolated state: " + why, star, alpha
        base = c0 + (w * w / ((1 + w) * alpha)) * (c0 - c1)
        new = self.resolve(base, self.explicit_part(star), h / alpha)
        return new, self.model.inadmissible(new), star, alpha

    def trial(self, c, h):
        if len(self.history) < 2:
            return self.euler_doubling(c, h)
        prev, cur = self.history
        full, why, _, _ = self._bdf2(prev, cur, h)
        if why:
            return None, math.inf, why
        half, why, star, alpha = self._bdf2(prev, cur, h / 2)
        if why:
            return None, math.inf, why
        two, why, star2, alpha2 = self._bdf2(cur, (cur[0] + h / 2, half), h / 2)
        if why:
            return None, math.inf, why
        self.lag = max(self.lag_of(half, star, h / 2, alpha), self.lag_of(two, star2, h / 2, alpha2))
        return two, _relative_error(two, full) / 3, None

    def accepted(self, t, c):
        super().accepted(t, c)
        self.history = (self.history + [(t, c)])[-2:]

    def max_step(self) -> float:
        if len(self.history) < 2:
            return math.inf
        return 2.0 * (self.history[1][0] - self.history[0][0])
