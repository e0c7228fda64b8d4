"""Convex splitting of the free energy (Eyre 1998): an implicit convex part, an explicit linear rest.

The bulk and wall energies are written as F = F_convex + F_concave with every
explicit (concave) force *linear* in c, so that the scheme's splitting defect is
known exactly and the nonlinear system of a step is the minimisation of a strictly
convex functional (unique solution, energy stable, c in (0, 1) for the log):

- regular solution: f_c = kT [c ln c + (1 - c) ln(1 - c)] (convex, singular at 0 and 1),
  f_e = omega c (1 - c), so f_e' = omega (1 - 2c) and f_e'' = -2 omega;
- double well rho (u^2 - d^2)^2 with u = c - (c_alpha + c_beta)/2, d = (c_beta - c_alpha)/2:
  f_c = rho u^4 (convex), f_e = -2 rho d^2 u^2 (concave), f_e'' = -4 rho d^2;
- wall energy f_w (neither convex nor concave on [0, 1]): f_w + A c^2/2 implicit and
  -A c^2/2 explicit, A = max over [0, 1] of -f_w'' (cubic: 6 sigma |cos alpha|;
  paper law: gamma max(cos alpha, 0)), which makes the implicit wall part convex.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .model import Model

CONVEX_SAFETY = 0.9


@dataclass(frozen=True)
class Splitting:
    """mu = mu_implicit(c) + mu_explicit(c) on the model's nodes, mu_explicit linear in c."""

    model: Model

    @cached_property
    def _wall_weight(self):
        m = self.model
        return 0.0 if m.wall is None else m.disc.wall_measure / m.disc.weights

    @cached_property
    def wall_shift(self) -> float:
        """A: the explicit wall coefficient that makes f_w + A c^2 / 2 convex on [0, 1]."""
        w = self.model.wall
        if w is None:
            return 0.0
        if w.law == "cubic":
            return 6.0 * w.coefficient * abs(w.cos_alpha)
        return w.coefficient * max(w.cos_alpha, 0.0)

    @property
    def concave_curvature(self) -> float:
        """f_e'' (a constant): -2 omega, or -4 rho d^2 for the double well."""
        fe = self.model.fe
        if fe.singular:
            return -2.0 * fe.omega
        d = 0.5 * (fe.c_beta - fe.c_alpha)
        return -4.0 * fe.rho * d * d

    def dfc(self, c):
        """f_c'(c) + the convex wall force (without -kappa Lc c)."""
        fe = self.model.fe
        if fe.singular:
            out = fe.kT * np.log(c / (1.0 - c))
        else:
            u = c - fe.midpoint
            out = 4.0 * fe.rho * u**3
        if self.model.wall is not None:
            out = out + self._wall_weight * (self.model.wall.dfw(c) + self.wall_shift * c)
        return out

    def d2fc(self, c):
        """The pointwise derivative of ``dfc``: D >= 0 in the Newton Jacobian."""
        fe = self.model.fe
        if fe.singular:
            out = fe.kT / (c * (1.0 - c))
        else:
            u = c - fe.midpoint
            out = 12.0 * fe.rho * u * u
        w = self.model.wall
        if w is not None:
            if w.law == "cubic":
                d2fw = -w.coefficient * w.cos_alpha * 6.0 * (1.0 - 2.0 * c)
            else:
                d2fw = -w.coefficient * w.cos_alpha * c
            out = out + self._wall_weight * (d2fw + self.wall_shift)
        return out

    def explicit(self, c):
        """mu_explicit(c): f_e'(c) - A c on walls. Linear: explicit(a) - explicit(b) = jacobian(a - b)."""
        fe = self.model.fe
        if fe.singular:
            out = fe.omega * (1.0 - 2.0 * c)
        else:
            u = c - fe.midpoint
            d = 0.5 * (fe.c_beta - fe.c_alpha)
            out = -4.0 * fe.rho * d * d * u
        if self.model.wall is not None:
            out = out - self._wall_weight * self.wall_shift * c
        return out

    @cached_property
    def explicit_diagonal(self):
        """d mu_explicit / dc at each node (a constant, or an array with walls): mu_explicit is linear."""
        return self.concave_curvature - self._wall_weight * self.wall_shift

    def curvature(self, c, theta: float):
        """D = f_c''(c) + theta f_e'': the Jacobian's pointwise curvature when a share theta of the
        (negative) explicit curvature is taken at the new level."""
        D = self.d2fc(c)
        return D + theta * self.explicit_diagonal if theta else D

    def explicit_jacobian(self, v):
        return self.explicit_diagonal * v

    @property
    def convex_curvature_min(self) -> float:
        """min f_c'' over (0, 1): 4 kT for the entropy (at c = 1/2), 0 for rho u^4; the wall's
        implicit part f_w + A c^2 / 2 is convex, so it only adds to it."""
        fe = self.model.fe
        return 4.0 * fe.kT if fe.singular else 0.0

    def implicit_weight(self, h: float, alpha: float = 1.0, energy_bound: bool = True) -> float:
        """theta: the share of the explicit (concave) force taken at the new time level.

        mu_E at theta c^{n+1} + (1 - theta) c* is consistent for any theta, and the splitting
        defect scales with 1 - theta. Two bounds keep the step safe (docs/schemes.md):
        - strict convexity of the step's functional: its second variation is at least
          (alpha / (h M)) |v|_{-1}^2 + kappa |grad v|^2 + (f_c''_min - theta L) |v|^2, and
          |v|^2 <= |v|_{-1} |grad v| makes it positive for
          theta L < f_c''_min + 2 sqrt(alpha kappa / (h M)): the solution is unique and Newton's
          method finds it (``CONVEX_SAFETY`` on the square root);
        - energy decrease of the Euler step, theta <= 1/2 + sqrt(kappa / (2 h M)) / L: mu_E is
          linear, so theta = 1/2 is the exact midpoint rule for the concave part.
        L = max|f_e''| with the wall shift.
        """
        L = self.lipschitz
        if L == 0.0:
            return 1.0
        kappa, M = self.model.fe.kappa, self.model.fe.M
        convex = (self.convex_curvature_min + CONVEX_SAFETY * 2.0 * np.sqrt(alpha * kappa / (h * M))) / L
        energy = 0.5 + np.sqrt(kappa / (2.0 * h * M)) / L if energy_bound else 1.0
        return float(min(1.0, convex, energy))

    @property
    def lipschitz(self) -> float:
        """Largest |d mu_explicit / dc| over the nodes: sets the Douglas-Dupont coefficient."""
        ww = self._wall_weight
        wmax = float(np.max(ww)) if np.ndim(ww) else 0.0
        return abs(self.concave_curvature) + wmax * self.wall_shift

    def douglas_dupont(self) -> float:
        """A_DD = M L^2 / 16: the regularisation A dt Lc (c^{n+1} - c^n) under which convex-splitting
        BDF2 decreases a modified energy (Yan, Chen, Wang & Wise 2018, A >= 1/16 in their units)."""
        return self.model.fe.M * self.lipschitz**2 / 16.0

